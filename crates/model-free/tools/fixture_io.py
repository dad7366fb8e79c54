"""Shared writer of the model-free fixtures: a minimal safetensors file of little-endian f32
tensors (no extra package needed). The algorithms' scripts (`make_<algo>_fixture.py`) import it;
run them from the repository root with a Python that has torch, e.g.
`python3 crates/model-free/tools/make_ppo_fixture.py`. The written files are committed, so the
tests never need torch."""
import json
import os
import struct

import torch

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures")


def save(name, tensors):
    """Writes `tensors` (name -> tensor) to tests/fixtures/<name>.safetensors."""
    os.makedirs(OUT, exist_ok=True)
    header, blobs, off = {}, [], 0
    for key in sorted(tensors):
        t = torch.as_tensor(tensors[key]).detach().contiguous().to(torch.float32)
        b = t.numpy().astype("<f4").tobytes()
        header[key] = {"dtype": "F32", "shape": list(t.shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(os.path.join(OUT, name + ".safetensors"), "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)
