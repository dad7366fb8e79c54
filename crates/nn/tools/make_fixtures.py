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


def symlog(x):
    return torch.sign(x) * torch.log1p(x.abs())


def symexp(x):
    return torch.sign(x) * torch.expm1(x.abs())


def two_hot(values, bins):
    """DreamerV3's two-hot targets: weight on the two bins around each value, ends clamped."""
    k = len(bins)
    below = (bins <= values[:, None]).sum(-1).clamp(1, k - 1) - 1
    above = below + 1
    lo, hi = bins[below], bins[above]
    w_above = ((values - lo) / (hi - lo)).clamp(0, 1)
    out = torch.zeros(len(values), k)
    out[torch.arange(len(values)), below] = 1 - w_above
    out[torch.arange(len(values)), above] += w_above
    return out


def dreamerv3_heads():
    """symlog, symexp and SiLU elementwise, a two-hot head's log-likelihood and mean, RMS norm,
    and return percentiles."""
    torch.manual_seed(4)
    x = (torch.randn(12) * 3).requires_grad_()
    probe = torch.randn(3, 12)
    ys = [symlog(x), symexp(x), F.silu(x)]
    (torch.stack(ys) * probe).sum().backward()
    out = {"x": x, "probe": probe, "symlog": ys[0], "symexp": ys[1], "silu": ys[2], "grad_x": x.grad}
    bins = torch.linspace(-4.0, 4.0, 17)
    logits = torch.randn(5, 17, requires_grad=True)
    values = torch.tensor([0.3, -1.26, 3.99, -7.5, 9.0])
    target = two_hot(values, bins)
    log_prob = (target * F.log_softmax(logits, -1)).sum(-1)
    mean = F.softmax(logits, -1) @ bins
    head_probe = torch.randn(5)
    ((log_prob + mean) * head_probe).sum().backward()
    out.update({"bins": bins, "logits": logits, "values": values, "two_hot": target,
                "log_prob": log_prob, "mean": mean, "head_probe": head_probe,
                "grad_logits": logits.grad})
    # RMS norm with a scale, and the 5th/95th percentiles of DreamerV3's return normalisation.
    xr = torch.randn(3, 8, requires_grad=True)
    gamma = (1 + 0.3 * torch.randn(8)).requires_grad_()
    yr = F.rms_norm(xr, (8,), gamma, eps=1e-5)
    rms_probe = torch.randn(3, 8)
    (yr * rms_probe).sum().backward()
    returns = torch.randn(37) * 4
    out.update({"rms_x": xr, "rms_gamma": gamma, "rms_y": yr, "rms_probe": rms_probe,
                "rms_grad_x": xr.grad, "rms_grad_gamma": gamma.grad, "returns": returns,
                "returns_q": torch.quantile(returns, torch.tensor([0.05, 0.95]))})
    save(os.path.join(OUT, "dreamerv3_heads.safetensors"), out)


CASES = {"mlp_and_adam": mlp_and_adam, "conv_net": conv_net, "gru_cell": gru_cell,
         "dreamerv3_heads": dreamerv3_heads}

if __name__ == "__main__":
    import sys
    os.makedirs(OUT, exist_ok=True)
    # All cases, or only those named: python3 crates/nn/tools/make_fixtures.py dreamerv3_heads
    for name in sys.argv[1:] or CASES:
        CASES[name]()
    print("torch", torch.__version__, "fixtures written to", os.path.abspath(OUT))
