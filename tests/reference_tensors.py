"""The safetensors reader the independent references share (tests/model/reference_forward.py,
tests/vision/reference_vision.py): numpy alone, every tensor as float64."""
import json
import os
import struct

import numpy as np


def read_tensors(folder, wanted=lambda name: True):
    """Every tensor of every *.safetensors file in `folder` whose name `wanted` accepts."""
    tensors = {}
    for file in sorted(os.listdir(folder)):
        if not file.endswith(".safetensors"):
            continue
        raw = open(os.path.join(folder, file), "rb").read()
        n = struct.unpack("<Q", raw[:8])[0]
        header = json.loads(raw[8:8 + n])
        header.pop("__metadata__", None)
        for name, info in header.items():
            if not wanted(name):
                continue
            a, b = info["data_offsets"]
            data = raw[8 + n + a:8 + n + b]
            if info["dtype"] == "BF16":
                x = (np.frombuffer(data, dtype="<u2").astype(np.uint32) << 16).view(np.float32)
            elif info["dtype"] == "F16":
                x = np.frombuffer(data, dtype="<f2")
            else:
                x = np.frombuffer(data, dtype="<f4")
            tensors[name] = x.astype(np.float64).reshape(info["shape"])
    return tensors
