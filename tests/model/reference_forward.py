#!/usr/bin/python3
"""An independent LLaMA forward pass for the engine's parity tests: numpy, float64, the whole
sequence at once (no KV cache), Hugging Face conventions (rotate_half RoPE, RMSNorm, gated FFN,
grouped-query attention by repeating key/value heads), and the config fields transformers'
LlamaForCausalLM honours: head_dim, rope_scaling (linear, dynamic, llama3; or rope_parameters),
attention_bias, mlp_bias, hidden_act (silu, gelu, gelu_pytorch_tanh, relu). Reads the checkpoint
with numpy alone.

usage: reference_forward.py MODEL_DIR REQUEST.json OUT.f64
REQUEST: {"ids": [...], or "inputs": [...] whose items are token ids or input embeddings of d floats
          (transformers' inputs_embeds, some rows looked up in embed_tokens: BOS, prefix vectors, ...),
          "hook": {"mode": "replace|add|scale|none", "layers": [...], "neurons": [...], "alpha": [...]},
          "chunks": [n1, n2, ...] (optional: the positions of each forward call, for dynamic RoPE,
                    whose frequencies follow the length a call reaches while cached keys keep theirs),
          "attribute": {"position": P, "token": t} (optional: every FFN neuron's direct contribution
                    to logit t at P, m(P) * s * (W_U[t] * g) . v with s the final norm's scale there)}
OUT: logits of every position, float64 [T, V], row-major; the recorded pre-hook activations at
the last position (and the contributions, per layer and neuron, with the logit) are printed as JSON."""
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from reference_tensors import read_tensors  # noqa: E402

model, request, out_path = sys.argv[1:4]
req = json.load(open(request))
config = json.load(open(os.path.join(model, "config.json")))
cfg = config.get("text_config", config)


W = {name.removeprefix("language_model."): x for name, x in read_tensors(model).items()}
L, d, H = cfg["num_hidden_layers"], cfg["hidden_size"], cfg["num_attention_heads"]
KV = cfg.get("num_key_value_heads") or H
hd, eps, theta = cfg.get("head_dim") or d // H, cfg.get("rms_norm_eps", 1e-6), cfg.get("rope_theta", 10000.0)
max_positions = cfg.get("max_position_embeddings", 2048)
scaling = cfg.get("rope_scaling") or cfg.get("rope_parameters") or {}
theta = scaling.get("rope_theta", theta)
rope_type = scaling.get("rope_type", scaling.get("type", "default"))
embed = W["model.embed_tokens.weight"]
lm_head = W.get("lm_head.weight", embed)
inputs = req["inputs"] if "inputs" in req else req["ids"]
x = np.stack([embed[item] if isinstance(item, int) else np.array(item, dtype=np.float64) for item in inputs])
assert x.shape[1] == d, "an input embedding must have d_model values"
T = x.shape[0]
hook = req.get("hook", {"mode": "none", "layers": [], "neurons": [], "alpha": []})


def rms(v, w):
    return v / np.sqrt((v * v).mean(axis=-1, keepdims=True) + eps) * w


def frequencies(seq_len):
    """transformers' modeling_rope_utils, for a call whose positions reach seq_len."""
    base = theta
    if rope_type == "dynamic" and seq_len > max_positions:
        f = scaling["factor"]
        base = theta * (f * seq_len / max_positions - (f - 1)) ** (hd / (hd - 2))
    inv = 1.0 / base ** (np.arange(0, hd, 2) / hd)
    if rope_type == "linear":
        inv = inv / scaling["factor"]
    elif rope_type == "llama3":
        f, low, high = scaling["factor"], scaling["low_freq_factor"], scaling["high_freq_factor"]
        original = scaling["original_max_position_embeddings"]
        wavelength = 2 * np.pi / inv
        smooth = np.clip((original / wavelength - low) / (high - low), 0.0, 1.0)
        inv = (1 - smooth) * inv / f + smooth * inv  # smooth 0: divided by factor, 1: kept
    else:
        assert rope_type in ("default", "dynamic"), rope_type
    return inv


# Each position turns with the frequencies of the call it entered in.
call_end = []
for n in req.get("chunks", [T]):
    call_end += [len(call_end) + n] * n
assert len(call_end) == T, "chunks must add up to the sequence"
angles = np.stack([t * frequencies(call_end[t]) for t in range(T)])
cos, sin = np.cos(np.concatenate([angles, angles], -1)), np.sin(np.concatenate([angles, angles], -1))

act = cfg.get("hidden_act", "silu")
activations = {
    "silu": lambda g: g / (1 + np.exp(-g)),
    "gelu": lambda g: 0.5 * g * (1 + np.vectorize(math.erf)(g / math.sqrt(2))),
    "gelu_pytorch_tanh": lambda g: 0.5 * g * (1 + np.tanh(math.sqrt(2 / math.pi) * (g + 0.044715 * g ** 3))),
    "relu": lambda g: np.maximum(g, 0),
}


def linear(h, name):
    """h W^T, plus the bias where the checkpoint has one."""
    return h @ W[name + ".weight"].T + W.get(name + ".bias", 0.0)


def rotate(v):  # v [heads, T, hd]
    half = v.shape[-1] // 2
    rotated = np.concatenate([-v[..., half:], v[..., :half]], -1)
    return v * cos + rotated * sin


recorded = [0.0] * len(hook["neurons"])
attribute = req.get("attribute")
written = []  # per layer, m at the attributed position after the hook
mask = np.triu(np.full((T, T), -np.inf), 1)
for l in range(L):
    p = f"model.layers.{l}."
    h = rms(x, W[p + "input_layernorm.weight"])
    q = linear(h, p + "self_attn.q_proj").reshape(T, H, hd).transpose(1, 0, 2)
    k = linear(h, p + "self_attn.k_proj").reshape(T, KV, hd).transpose(1, 0, 2)
    v = linear(h, p + "self_attn.v_proj").reshape(T, KV, hd).transpose(1, 0, 2)
    q, k = rotate(q), rotate(k)
    k, v = np.repeat(k, H // KV, axis=0), np.repeat(v, H // KV, axis=0)
    s = q @ k.transpose(0, 2, 1) / np.sqrt(hd) + mask
    s = np.exp(s - s.max(-1, keepdims=True))
    s /= s.sum(-1, keepdims=True)
    a = (s @ v).transpose(1, 0, 2).reshape(T, H * hd)
    x = x + linear(a, p + "self_attn.o_proj")
    h = rms(x, W[p + "post_attention_layernorm.weight"])
    m = activations[act](linear(h, p + "mlp.gate_proj")) * linear(h, p + "mlp.up_proj")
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
    if attribute:
        written.append(m[attribute["position"]].copy())
    x = x + linear(m, p + "mlp.down_proj")
logits = rms(x, W["model.norm.weight"]) @ lm_head.T
logits.astype("<f8").tofile(out_path)
result = {"recorded": recorded, "shape": list(logits.shape)}
if attribute:
    P, t = attribute["position"], attribute["token"]
    s = 1.0 / math.sqrt(np.mean(x[P] ** 2) + eps)
    u = s * lm_head[t] * W["model.norm.weight"]
    result["logit"] = float(logits[P, t])
    result["contributions"] = [(written[l] * (W[f"model.layers.{l}.mlp.down_proj.weight"].T @ u)).tolist() for l in range(L)]
print(json.dumps(result))
