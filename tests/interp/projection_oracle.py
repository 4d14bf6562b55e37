#!/usr/bin/python3
"""An independent oracle for interp's projection cache, in numpy alone.

It shares no code with interp: it decodes the model's safetensors bytes itself (the 8-byte header
length, the header JSON, F32/F16/BF16 data; model.safetensors or the shards named by
model.safetensors.index.json), reads config.json (plain LLaMA or OpenVLA's text_config), and for
every neuron of the cache's layers computes, in float64, the logits z = W_out v of its value vector
v (column of down_proj; model.norm first under final_norm), the log-sum-exp, the softmax, the
top-k ids and probabilities, and sem = sum over the top-k of p(w) e(w) with e = embed_tokens. It
reads the cache the same way (as the README shows) and prints, as JSON, how far the cache is from
these numbers; the test holds the tolerances.

usage: projection_oracle.py CACHE MODEL_DIR"""
import json
import os
import re
import struct
import sys

import numpy as np


def read_safetensors(path):
    """{name: array} of a safetensors file, and its __metadata__; BF16 is widened to float32."""
    with open(path, "rb") as f:
        raw = f.read()
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8:8 + n])
    meta = header.pop("__metadata__", {})
    data = raw[8 + n:]
    tensors = {}
    for name, info in header.items():
        a, b = info["data_offsets"]
        chunk = data[a:b]
        dtype = info["dtype"]
        if dtype == "BF16":  # the high half of an IEEE float32
            array = (np.frombuffer(chunk, dtype="<u2").astype(np.uint32) << 16).view(np.float32)
        else:
            array = np.frombuffer(chunk, dtype={"F32": "<f4", "F16": "<f2", "I32": "<i4"}[dtype])
        tensors[name] = array.reshape(info["shape"])
    return tensors, meta


def read_model(model_dir):
    config = json.load(open(os.path.join(model_dir, "config.json")))
    llama = config.get("text_config", config)
    index = os.path.join(model_dir, "model.safetensors.index.json")
    files = sorted(set(json.load(open(index))["weight_map"].values())) if os.path.exists(index) else ["model.safetensors"]
    tensors = {}
    for name in files:
        tensors.update(read_safetensors(os.path.join(model_dir, name))[0])
    prefix = "language_model." if "language_model.model.embed_tokens.weight" in tensors else ""
    return llama, lambda name: tensors[prefix + name].astype(np.float64), prefix + "lm_head.weight" in tensors


def main():
    cache_path, model_dir = sys.argv[1], sys.argv[2]
    cache, meta = read_safetensors(cache_path)
    llama, weight, has_lm_head = read_model(model_dir)
    options = dict(re.findall(r"(\w+)=(\S+)", meta["options"]))
    k, d_ff = int(meta["k"]), int(meta["d_ff"])
    begin, end = int(meta["layer_begin"]), int(meta["layer_end"])
    final_norm = options["final_norm"] in ("1", "true")
    embed = weight("model.embed_tokens.weight")
    w_out = weight("lm_head.weight") if options["unembed"] == "lm_head" and has_lm_head else embed
    eps = float(llama.get("rms_norm_eps", 1e-6))

    worst = {"prob_rel": 0.0, "lse_rel": 0.0, "sem_norm_rel": 0.0, "sem_rel": 0.0, "tie_gap": 0.0}
    id_mismatches = 0
    probs_all = []
    for layer in range(begin, end):
        v = weight(f"model.layers.{layer}.mlp.down_proj.weight")  # [d, d_ff]: column i is neuron i
        if final_norm:
            v = v / np.sqrt((v * v).mean(axis=0, keepdims=True) + eps) * weight("model.norm.weight")[:, None]
        z = (w_out @ v).T  # [d_ff, V]
        m = z.max(axis=1, keepdims=True)
        lse = (m + np.log(np.exp(z - m).sum(axis=1, keepdims=True)))[:, 0]
        p = np.exp(z - lse[:, None])
        order = np.argsort(-z, axis=1, kind="stable")[:, :k]
        rows = slice((layer - begin) * d_ff, (layer - begin + 1) * d_ff)
        ids, probs = cache["topk_ids"][rows].astype(np.int64), cache["topk_probs"][rows].astype(np.float64)
        n = np.arange(d_ff)[:, None]
        differ = ids != order
        id_mismatches += int(differ.sum())
        if differ.any():  # a swap is only allowed between near-ties
            worst["tie_gap"] = max(worst["tie_gap"], float(np.abs(p[n, ids] - p[n, order])[differ].max()))
        exact = p[n, ids]
        worst["prob_rel"] = max(worst["prob_rel"], float((np.abs(probs - exact) / exact).max()))
        worst["lse_rel"] = max(worst["lse_rel"],
                               float((np.abs(cache["lse"][rows] - lse) / np.maximum(1.0, np.abs(lse))).max()))
        sem = np.einsum("nk,nkd->nd", p[n, order], embed[order])
        norm = np.linalg.norm(sem, axis=1)
        worst["sem_norm_rel"] = max(worst["sem_norm_rel"], float((np.abs(cache["sem_norm"][rows] - norm) / norm).max()))
        if "sem" in cache:
            diff = np.linalg.norm(cache["sem"][rows].astype(np.float64) - sem, axis=1)
            worst["sem_rel"] = max(worst["sem_rel"], float((diff / norm).max()))
        probs_all.append(probs.sum(axis=1).max())

    config = json.load(open(os.path.join(model_dir, "config.json")))
    plants = config.get("interp_synthetic", {}).get("plants", [])
    print(json.dumps({
        "metadata": meta,
        "shapes": {name: list(t.shape) for name, t in cache.items()},
        "rows_checked": (end - begin) * d_ff,
        "id_mismatches": id_mismatches,
        "worst": worst,
        "prob_sums_max": float(max(probs_all)),
        # each planted neuron of these layers: its tokens, the cache's top token, and the cache's
        # probability mass on the planted tokens
        "planted": [{"flat": q["flat"], "tokens": q["token_ids"], "top": int(ids[0]),
                     "mass": float(sum(pr for i, pr in zip(ids, probs) if i in q["token_ids"]))}
                    for q in plants if begin * d_ff <= q["flat"] < end * d_ff
                    for ids, probs in [(cache["topk_ids"][q["flat"] - begin * d_ff].tolist(),
                                        cache["topk_probs"][q["flat"] - begin * d_ff].tolist())]],
    }))


main()
