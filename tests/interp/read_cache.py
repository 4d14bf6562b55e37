#!/usr/bin/python3
"""Reads a projection cache with numpy alone (as the README shows) and prints, as JSON, the
metadata and the top token of each neuron planted in the model: an independent reader of the format.

usage: read_cache.py CACHE MODEL_DIR"""
import json
import struct
import sys

import numpy as np

cache, model = sys.argv[1], sys.argv[2]
with open(cache, "rb") as f:
    n = struct.unpack("<Q", f.read(8))[0]
    header = json.loads(f.read(n))
    data = f.read()
meta = header.pop("__metadata__")
types = {"F32": np.float32, "I32": np.int32, "F16": np.float16}
t = {k: np.frombuffer(data[v["data_offsets"][0]:v["data_offsets"][1]], dtype=types[v["dtype"]]).reshape(v["shape"])
     for k, v in header.items()}
first = int(meta["layer_begin"]) * int(meta["d_ff"])
plants = json.load(open(model + "/config.json"))["interp_synthetic"]["plants"]
out = {"metadata": meta, "shapes": {k: list(v.shape) for k, v in t.items()},
       "prob_sums_max": float(t["topk_probs"].sum(axis=1).max()),
       "planted": [{"flat": p["flat"], "expected": p["token_ids"][0],
                    "top": int(t["topk_ids"][p["flat"] - first][0]),
                    "p": float(t["topk_probs"][p["flat"] - first][0])} for p in plants]}
print(json.dumps(out))
