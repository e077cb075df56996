#!/usr/bin/python3
"""A SimBa policy made in PyTorch, saved for simba's C++ (examples/torch_policy_in_cpp.cpp):

  /usr/bin/python3 examples/torch_policy.py DIR

writes DIR/torch_actor.safetensors (the Actor's state_dict, float32, PyTorch's names) and
DIR/torch_actions.safetensors (observations and PyTorch's deterministic actions, tanh(mean), for
the C++ side to compare with). safetensors is written by hand from numpy: Debian has no
`safetensors` package. Needs python3-torch (Debian's /usr/bin/python3).
"""

import json
import os
import struct
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "benchmarks",
                                "pytorch"))
from simba_torch import Actor  # noqa: E402

OBS, ACT, HIDDEN, BLOCKS = 3, 1, 64, 1  # Pendulum's sizes; the C++ side builds the same actor


def save_safetensors(path, tensors):
    """name -> float32 torch.Tensor, in C order, as the safetensors format lays them out."""
    header, blobs, offset = {}, [], 0
    for name, t in tensors.items():
        b = t.detach().to(torch.float32).contiguous().numpy().astype("<f4").tobytes()
        header[name] = {"dtype": "F32", "shape": list(t.shape),
                        "data_offsets": [offset, offset + len(b)]}
        offset += len(b)
        blobs.append(b)
    text = json.dumps(header).encode("utf-8")
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + b"".join(blobs))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    torch.manual_seed(0)
    actor = Actor(OBS, HIDDEN, BLOCKS, ACT)
    with torch.no_grad():  # stands for training: every weight moved off its initial value
        for p in actor.parameters():
            p.add_(0.1 * torch.randn_like(p))
        obs = torch.randn(8, OBS)
        action = torch.tanh(actor.mean(actor.encoder(obs)))
    save_safetensors(os.path.join(out, "torch_actor.safetensors"), actor.state_dict())
    save_safetensors(os.path.join(out, "torch_actions.safetensors"),
                     {"observation": obs, "action": action})
    print(f"PyTorch: saved {len(actor.state_dict())} tensors; actions "
          + " ".join(f"{a:.6f}" for a in action[:, 0].tolist()))


if __name__ == "__main__":
    main()
