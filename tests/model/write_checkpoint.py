#!/usr/bin/python3
"""An independent safetensors writer for the tests: a tiny LLaMA checkpoint assembled with numpy,
struct and json only, so the C++ reader is checked against bytes it did not write itself.

usage: write_checkpoint.py OUT_DIR DTYPE(f32|f16|bf16) SHARDS(1|2) LAYOUT(llama|openvla) [CONFIG.json-text]
Writes config.json, the safetensors file(s) (and index), and expected.json: for each tensor its
shape and the values of its first row (or elements) as the reader must decode them. The optional
last argument is merged into the LLaMA config (head_dim, rope_scaling, hidden_act, ...); with
attention_bias or mlp_bias true the projections get their .bias tensors. Weights are scaled by
1/sqrt(fan-in), so that activations stay of order one and softmax does not saturate."""
import json
import os
import struct
import sys

import numpy as np

out, dtype, shards, layout = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
overrides = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(1234)
L, D, F, H, KV, V = 2, 16, 24, 4, 2, 70
HD = overrides.get("head_dim") or D // H
prefix = "language_model." if layout == "openvla" else ""


def to_bf16_bits(x):
    """Round float32 to bfloat16, nearest-even, returning the uint16 bit patterns."""
    bits = x.astype(np.float32).view(np.uint32).astype(np.uint64)
    bits = (bits + 0x7FFF + ((bits >> 16) & 1)) >> 16
    return bits.astype(np.uint16)


def encode(x):
    """Returns (safetensors dtype, bytes, the float64 values a reader must decode)."""
    if dtype == "f32":
        a = x.astype("<f4")
        return "F32", a.tobytes(), a.astype(np.float64)
    if dtype == "f16":
        a = x.astype("<f2")
        return "F16", a.tobytes(), a.astype(np.float64)
    bits = to_bf16_bits(x).astype("<u2")
    decoded = (bits.astype(np.uint32) << 16).view(np.float32)
    return "BF16", bits.tobytes(), decoded.astype(np.float64)


shapes = {"model.embed_tokens.weight": (V, D), "model.norm.weight": (D,), "lm_head.weight": (V, D)}
for l in range(L):
    b = f"model.layers.{l}."
    shapes.update({
        b + "input_layernorm.weight": (D,), b + "post_attention_layernorm.weight": (D,),
        b + "self_attn.q_proj.weight": (H * HD, D), b + "self_attn.k_proj.weight": (KV * HD, D),
        b + "self_attn.v_proj.weight": (KV * HD, D), b + "self_attn.o_proj.weight": (D, H * HD),
        b + "mlp.gate_proj.weight": (F, D), b + "mlp.up_proj.weight": (F, D), b + "mlp.down_proj.weight": (D, F),
    })
    for flag, group in (("attention_bias", "self_attn"), ("mlp_bias", "mlp")):
        if overrides.get(flag):
            for name in [n for n in shapes if n.startswith(b + group + ".")]:
                shapes[name.removesuffix(".weight") + ".bias"] = (shapes[name][0],)

names = sorted(shapes)
groups = [names[i::shards] for i in range(shards)]
expected, weight_map = {}, {}
for s, group in enumerate(groups):
    fname = "model.safetensors" if shards == 1 else f"model-{s + 1:05d}-of-{shards:05d}.safetensors"
    header, blobs, offset = {"__metadata__": {"format": "pt"}}, [], 0
    for name in group:
        shape = shapes[name]
        x = rng.standard_normal(shape) / (np.sqrt(shape[1]) if len(shape) == 2 and "embed" not in name else 1.0)
        x = x.astype(np.float32)
        st_dtype, blob, decoded = encode(x)
        full = prefix + name
        header[full] = {"dtype": st_dtype, "shape": list(shapes[name]), "data_offsets": [offset, offset + len(blob)]}
        offset += len(blob)
        blobs.append(blob)
        first = decoded.reshape(shapes[name][0], -1)[0] if len(shapes[name]) == 2 else decoded
        expected[full] = {"shape": list(shapes[name]), "first_row": first.tolist(), "file": fname}
        weight_map[full] = fname
    text = json.dumps(header).encode()
    with open(os.path.join(out, fname), "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + b"".join(blobs))

if shards > 1:
    with open(os.path.join(out, "model.safetensors.index.json"), "w") as f:
        json.dump({"metadata": {"total_size": 0}, "weight_map": weight_map}, f)

llama = {"model_type": "llama", "hidden_size": D, "intermediate_size": F, "num_hidden_layers": L,
         "num_attention_heads": H, "num_key_value_heads": KV, "vocab_size": V, "rms_norm_eps": 1e-5, **overrides}
config = ({"architectures": ["OpenVLAForActionPrediction"], "model_type": "openvla", "text_config": llama}
          if layout == "openvla" else dict(llama, architectures=["LlamaForCausalLM"]))
with open(os.path.join(out, "config.json"), "w") as f:
    json.dump(config, f)
with open(os.path.join(out, "expected.json"), "w") as f:
    json.dump(expected, f)
