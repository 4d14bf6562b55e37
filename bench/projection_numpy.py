#!/usr/bin/python3
"""The straightforward numpy way to project one layer, for comparison with bench/projection:
logits of the whole layer at once, softmax, argpartition top-k, semantic embeddings.

usage: projection_numpy.py MODEL_DIR [LAYER]   (reads the safetensors files with numpy alone)"""
import json
import os
import struct
import sys
import time

import numpy as np

model, layer = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 0
files = sorted(f for f in os.listdir(model) if f.endswith(".safetensors"))
tensors = {}
for name in files:
    path = os.path.join(model, name)
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
    header.pop("__metadata__", None)
    raw = np.memmap(path, dtype=np.uint8, mode="r", offset=8 + n)
    for key, info in header.items():
        tensors[key] = (raw, info)


def load(suffix):
    key = next(k for k in tensors if k.endswith(suffix))
    raw, info = tensors[key]
    begin, end = info["data_offsets"]
    if info["dtype"] == "BF16":
        bits = np.frombuffer(raw[begin:end], dtype=np.uint16).astype(np.uint32) << 16
        return bits.view(np.float32).reshape(info["shape"])
    return np.frombuffer(raw[begin:end], dtype=np.float32).reshape(info["shape"])


start = time.time()
w_out = load("lm_head.weight")
embed = load("model.embed_tokens.weight")
values = load(f"model.layers.{layer}.mlp.down_proj.weight")  # [d, d_ff]: value vectors are columns
logits = w_out @ values                                        # [V, d_ff]
logits -= logits.max(axis=0, keepdims=True)
probs = np.exp(logits)
probs /= probs.sum(axis=0, keepdims=True)
top = np.argpartition(-probs, 20, axis=0)[:20]                 # [20, d_ff]
top_p = np.take_along_axis(probs, top, axis=0)
sem = np.einsum("kn,knd->nd", top_p, embed[top])
elapsed = time.time() - start
print(f"numpy: layer {layer} ({values.shape[1]} neurons x {w_out.shape[0]} rows x {w_out.shape[1]}) in {elapsed:.1f} s")
