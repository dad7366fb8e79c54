"""Writes the PyTorch reference fixtures for crates/nn/tests/fixtures.rs.

Run from the repository root: python3 crates/nn/tools/make_fixtures.py
Needs torch (CPU is enough); the written files are committed, so tests never need torch.

Conventions of the written tensors (those of the nn crate): images NHWC; Conv2d weights
[C_out, k, k, C_in]; ConvTranspose2d weights [C_in, k, k, C_out]; Linear weights [out, in] and
GRU weights as torch.nn.GRUCell (gate order r, z, n). Each case computes a scalar
loss = sum(output * probe) with a fixed probe tensor and records gradients of that loss.
"""
import json
import os
import struct

import torch
import torch.nn as nn
import torch.nn.functional as F

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures")


def save(path, tensors):
    """Minimal safetensors writer (little-endian f32), so no extra package is needed."""
    header, blobs, off = {}, [], 0
    for name in sorted(tensors):
        t = tensors[name].detach().contiguous().to(torch.float32)
        b = t.numpy().astype("<f4").tobytes()
        header[name] = {"dtype": "F32", "shape": list(t.shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def nhwc(t):
    return t.permute(0, 2, 3, 1)


def mlp_and_adam():
    torch.manual_seed(1)
    l1, l2 = nn.Linear(5, 7), nn.Linear(7, 3)
    x = torch.randn(4, 5, requires_grad=True)
    probe = torch.randn(4, 3)
    y = l2(F.elu(l1(x)))
    (y * probe).sum().backward()
    out = {"x": x, "probe": probe, "y": y, "grad_x": x.grad}
    for n, l in (("l1", l1), ("l2", l2)):
        out[f"{n}/weight"], out[f"{n}/bias"] = l.weight.clone(), l.bias.clone()
        out[f"grad/{n}/weight"], out[f"grad/{n}/bias"] = l.weight.grad.clone(), l.bias.grad.clone()
    # Two Adam steps (weight decay 0.1) on the same gradients after clipping them to norm 0.5.
    params = [l1.weight, l1.bias, l2.weight, l2.bias]
    out["norm_before_clip"] = torch.nn.utils.clip_grad_norm_(params, 0.5).reshape(1)
    opt = torch.optim.Adam(params, lr=0.01, betas=(0.9, 0.99), eps=1e-6, weight_decay=0.1)
    opt.step()
    opt.step()
    for n, l in (("l1", l1), ("l2", l2)):
        out[f"adam2/{n}/weight"], out[f"adam2/{n}/bias"] = l.weight.clone(), l.bias.clone()
    save(os.path.join(OUT, "mlp_adam.safetensors"), out)


def conv_net():
    torch.manual_seed(2)
    conv = nn.Conv2d(2, 3, 3, stride=2, padding=1)
    deconv = nn.ConvTranspose2d(3, 2, 4, stride=2, padding=1)
    x = torch.randn(2, 2, 7, 7, requires_grad=True)
    y = deconv(F.relu(conv(x)))
    probe = torch.randn_like(y)
    (y * probe).sum().backward()
    out = {
        "x": nhwc(x), "probe": nhwc(probe), "y": nhwc(y), "grad_x": nhwc(x.grad),
        "conv/weight": conv.weight.permute(0, 2, 3, 1), "conv/bias": conv.bias,
        "deconv/weight": deconv.weight.permute(0, 2, 3, 1), "deconv/bias": deconv.bias,
        "grad/conv/weight": conv.weight.grad.permute(0, 2, 3, 1), "grad/conv/bias": conv.bias.grad,
        "grad/deconv/weight": deconv.weight.grad.permute(0, 2, 3, 1), "grad/deconv/bias": deconv.bias.grad,
    }
    save(os.path.join(OUT, "conv_net.safetensors"), out)


def gru_cell():
    torch.manual_seed(3)
    cell = nn.GRUCell(4, 3)
    x = torch.randn(2, 4, requires_grad=True)
    h = torch.randn(2, 3, requires_grad=True)
    y = cell(x, h)
    probe = torch.randn_like(y)
    (y * probe).sum().backward()
    out = {"x": x, "h": h, "probe": probe, "y": y, "grad_x": x.grad, "grad_h": h.grad}
    for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
        p = getattr(cell, n)
        out[f"gru/{n}"], out[f"grad/gru/{n}"] = p, p.grad
    save(os.path.join(OUT, "gru_cell.safetensors"), out)


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    mlp_and_adam()
    conv_net()
    gru_cell()
    print("torch", torch.__version__, "fixtures written to", os.path.abspath(OUT))
