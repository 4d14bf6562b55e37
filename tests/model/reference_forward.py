#!/usr/bin/python3
"""An independent LLaMA forward pass for the engine's parity tests: numpy, float64, the whole
sequence at once (no KV cache), Hugging Face conventions (rotate_half RoPE, RMSNorm, SwiGLU,
grouped-query attention by repeating key/value heads). Reads the checkpoint with numpy alone.

usage: reference_forward.py MODEL_DIR REQUEST.json OUT.f64
REQUEST: {"ids": [...], "prefix": [[d floats], ...] (optional, inserted after the first id),
          "hook": {"mode": "replace|add|scale|none", "layers": [...], "neurons": [...], "alpha": [...]}}
OUT: logits of every position, float64 [T, V], row-major; the recorded pre-hook activations at
the last position are printed as JSON."""
import json
import os
import struct
import sys

import numpy as np

model, request, out_path = sys.argv[1:4]
req = json.load(open(request))
config = json.load(open(os.path.join(model, "config.json")))
cfg = config.get("text_config", config)


def load_all():
    tensors = {}
    for name in sorted(os.listdir(model)):
        if not name.endswith(".safetensors"):
            continue
        raw = open(os.path.join(model, name), "rb").read()
        n = struct.unpack("<Q", raw[:8])[0]
        header = json.loads(raw[8:8 + n])
        header.pop("__metadata__", None)
        for key, info in header.items():
            a, b = info["data_offsets"]
            data = raw[8 + n + a:8 + n + b]
            if info["dtype"] == "BF16":
                x = (np.frombuffer(data, dtype="<u2").astype(np.uint32) << 16).view(np.float32)
            elif info["dtype"] == "F16":
                x = np.frombuffer(data, dtype="<f2")
            else:
                x = np.frombuffer(data, dtype="<f4")
            tensors[key.removeprefix("language_model.")] = x.astype(np.float64).reshape(info["shape"])
    return tensors


W = load_all()
L, d, H = cfg["num_hidden_layers"], cfg["hidden_size"], cfg["num_attention_heads"]
KV = cfg.get("num_key_value_heads") or H
hd, eps, theta = d // H, cfg.get("rms_norm_eps", 1e-6), cfg.get("rope_theta", 10000.0)
embed = W["model.embed_tokens.weight"]
lm_head = W.get("lm_head.weight", embed)
ids = req["ids"]
rows = [embed[ids[0]]] + [np.array(p, dtype=np.float64) for p in req.get("prefix", [])] + [embed[i] for i in ids[1:]]
x = np.stack(rows)
T = x.shape[0]
hook = req.get("hook", {"mode": "none", "layers": [], "neurons": [], "alpha": []})


def rms(v, w):
    return v / np.sqrt((v * v).mean(axis=-1, keepdims=True) + eps) * w


inv_freq = 1.0 / theta ** (np.arange(0, hd, 2) / hd)
angles = np.outer(np.arange(T), inv_freq)
cos, sin = np.cos(np.concatenate([angles, angles], -1)), np.sin(np.concatenate([angles, angles], -1))


def rotate(v):  # v [heads, T, hd]
    half = v.shape[-1] // 2
    rotated = np.concatenate([-v[..., half:], v[..., :half]], -1)
    return v * cos + rotated * sin


recorded = [0.0] * len(hook["neurons"])
mask = np.triu(np.full((T, T), -np.inf), 1)
for l in range(L):
    p = f"model.layers.{l}."
    h = rms(x, W[p + "input_layernorm.weight"])
    q = (h @ W[p + "self_attn.q_proj.weight"].T).reshape(T, H, hd).transpose(1, 0, 2)
    k = (h @ W[p + "self_attn.k_proj.weight"].T).reshape(T, KV, hd).transpose(1, 0, 2)
    v = (h @ W[p + "self_attn.v_proj.weight"].T).reshape(T, KV, hd).transpose(1, 0, 2)
    q, k = rotate(q), rotate(k)
    k, v = np.repeat(k, H // KV, axis=0), np.repeat(v, H // KV, axis=0)
    s = q @ k.transpose(0, 2, 1) / np.sqrt(hd) + mask
    s = np.exp(s - s.max(-1, keepdims=True))
    s /= s.sum(-1, keepdims=True)
    a = (s @ v).transpose(1, 0, 2).reshape(T, H * hd)
    x = x + a @ W[p + "self_attn.o_proj.weight"].T
    h = rms(x, W[p + "post_attention_layernorm.weight"])
    g = h @ W[p + "mlp.gate_proj.weight"].T
    m = g / (1 + np.exp(-g)) * (h @ W[p + "mlp.up_proj.weight"].T)
    for n, (layer, neuron) in enumerate(zip(hook["layers"], hook["neurons"])):
        if layer != l:
            continue
        recorded[n] = float(m[-1, neuron])
        if hook["mode"] == "replace":
            m[:, neuron] = hook["alpha"][n]
        elif hook["mode"] == "add":
            m[:, neuron] += hook["alpha"][n]
        elif hook["mode"] == "scale":
            m[:, neuron] *= hook["alpha"][n]
    x = x + m @ W[p + "mlp.down_proj.weight"].T
logits = rms(x, W["model.norm.weight"]) @ lm_head.T
logits.astype("<f8").tofile(out_path)
print(json.dumps({"recorded": recorded, "shape": list(logits.shape)}))
