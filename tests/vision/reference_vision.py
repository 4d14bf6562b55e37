#!/usr/bin/python3
"""An independent computation of OpenVLA's image path for the vision parity tests: torch, float64,
written from timm's VisionTransformer and OpenVLA's PrismaticVisionBackbone as documented (no code
shared with interp). Reads the checkpoint's safetensors with numpy alone.

usage: reference_vision.py MODEL_DIR PIXELS.f32 OUT.f64 [VARIANT]
PIXELS: float32 [6, S, S], channels 0-2 for the DINOv2 tower, 3-5 for the SigLIP tower.
OUT: float64, the fused features [patches, W0 + W1] followed by the projected rows [patches, d].
VARIANT (to show each feature matters; the parity test expects these to disagree):
  no-layerscale   LayerScale treated as 1
  no-registers    the register tokens left out
  last-block      the last block's output read instead of the second-to-last
  siglip-first    the towers' features concatenated SigLIP first"""
import json
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from reference_tensors import read_tensors  # noqa: E402

model_dir, pixels_path, out_path = sys.argv[1:4]
variant = sys.argv[4] if len(sys.argv) > 4 else ""
config = json.load(open(os.path.join(model_dir, "config.json")))
torch.set_default_dtype(torch.float64)


W = {name: torch.from_numpy(x) for name, x in read_tensors(model_dir, lambda n: not n.startswith("language_model.")).items()}
S = config.get("image_sizes", [224])[0]
pixels = torch.from_numpy(np.fromfile(pixels_path, dtype="<f4").astype(np.float64).reshape(6, S, S))
HEADS_OF = {"vit_large_": 16, "vit_so400m_": 16, "vit_base_": 12, "vit_small_": 6}


def heads_of(k):
    if "vision_heads" in config:
        return config["vision_heads"][k]
    tid = config["timm_model_ids"][k]
    return next(h for p, h in HEADS_OF.items() if tid.startswith(p))


def tower(prefix, image, heads):
    """timm VisionTransformer.get_intermediate_layers(n={depth - 2}), prefix tokens dropped."""
    conv = W[prefix + "patch_embed.proj.weight"]
    width, patch = conv.shape[0], conv.shape[2]
    x = torch.nn.functional.conv2d(image[None], conv, W[prefix + "patch_embed.proj.bias"], stride=patch)
    x = x.flatten(2).transpose(1, 2)[0]  # [patches, width], row-major patch order
    x = x + W[prefix + "pos_embed"][0]  # DINOv2 (no_embed_class) and SigLIP: patches only
    prefix_tokens = []
    if prefix + "cls_token" in W:
        prefix_tokens.append(W[prefix + "cls_token"][0])
    if prefix + "reg_token" in W and variant != "no-registers":
        prefix_tokens.append(W[prefix + "reg_token"][0])
    n_prefix = sum(t.shape[0] for t in prefix_tokens)
    x = torch.cat(prefix_tokens + [x])
    depth = 0
    while f"{prefix}blocks.{depth}.norm1.weight" in W:
        depth += 1
    read = depth - 1 if variant == "last-block" else depth - 2
    hd = width // heads
    for b in range(read + 1):
        p = f"{prefix}blocks.{b}."

        def ls(name):
            if variant == "no-layerscale" or p + name + ".scale_factor" not in W:
                return 1.0
            return W[p + name + ".scale_factor"]

        def lin(h, name):
            return h @ W[p + name + ".weight"].T + W[p + name + ".bias"]

        h = torch.nn.functional.layer_norm(x, (width,), W[p + "norm1.weight"], W[p + "norm1.bias"], eps=1e-6)
        qkv = lin(h, "attn.qkv").reshape(-1, 3, heads, hd).permute(1, 2, 0, 3)  # [3, heads, T, hd]
        q, k, v = qkv[0], qkv[1], qkv[2]
        a = torch.softmax(q @ k.transpose(-1, -2) * hd ** -0.5, dim=-1) @ v
        x = x + ls("ls1") * lin(a.transpose(0, 1).reshape(-1, width), "attn.proj")
        h = torch.nn.functional.layer_norm(x, (width,), W[p + "norm2.weight"], W[p + "norm2.bias"], eps=1e-6)
        m = torch.nn.functional.gelu(lin(h, "mlp.fc1"))  # exact erf GELU
        x = x + ls("ls2") * lin(m, "mlp.fc2")
    return x[n_prefix:]


dino = tower("vision_backbone.featurizer.", pixels[:3], heads_of(0))
siglip = tower("vision_backbone.fused_featurizer.", pixels[3:], heads_of(1))
features = torch.cat([siglip, dino] if variant == "siglip-first" else [dino, siglip], dim=1)


def fc(h, name):
    return h @ W[f"projector.{name}.weight"].T + W[f"projector.{name}.bias"]


gelu = torch.nn.functional.gelu
projected = fc(gelu(fc(gelu(fc(features, "fc1")), "fc2")), "fc3")
np.concatenate([features.numpy().ravel(), projected.numpy().ravel()]).astype("<f8").tofile(out_path)
