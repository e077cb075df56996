#!/usr/bin/python3
"""PyTorch side of tests/interop/torch_roundtrip_test.cpp: the SimBa actor and critic of
benchmarks/pytorch/simba_torch.py, their state_dicts as safetensors written and read by hand from
numpy (the `safetensors` package is not in Debian), and the outputs the C++ side compares.

  torch_interop.py export DIR DTYPE   writes DIR/torch_actor.safetensors, torch_critic.safetensors
                                      (state_dicts, PyTorch names) and torch_io.safetensors (inputs
                                      obs, act, noise and PyTorch's mean, log_std, action, log_prob, q)
  torch_interop.py check DIR DTYPE    loads DIR/simba_actor.safetensors and simba_critic.safetensors
                                      (written by simba under PyTorch names) with
                                      load_state_dict(strict=True), runs them on the inputs of
                                      DIR/simba_io.safetensors and compares with simba's outputs
                                      there; prints one line per output and exits 1 beyond the bound

DTYPE is float64 or float32. Sizes: observation 5, action 3, width 32; actor 1 block, critic 2.
Errors are relative to each output's scale: max |torch - simba| / max |simba|; bounds 1e-12 in
float64, 1e-6 in float32 (1e-5 for the float32 sampled action: see bound()).
Run with Debian's /usr/bin/python3 (python3-torch).
"""

import json
import os
import struct
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "benchmarks", "pytorch"))
import simba_torch  # noqa: E402

OBS, ACT, HIDDEN, BATCH = 5, 3, 32, 64
BOUND = {"float64": 1e-12, "float32": 1e-6}
NAMES = {torch.float64: "F64", torch.float32: "F32"}
NUMPY = {"F64": "<f8", "F32": "<f4"}


def save_safetensors(path, tensors, metadata=None):
    """tensors: name -> torch.Tensor (float64 or float32), written in order."""
    header, blobs, offset = {}, [], 0
    if metadata:
        header["__metadata__"] = metadata
    for name, t in tensors.items():
        a = t.detach().cpu().contiguous().numpy()
        b = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        header[name] = {"dtype": NAMES[t.dtype], "shape": list(a.shape),
                        "data_offsets": [offset, offset + len(b)]}
        offset += len(b)
        blobs.append(b)
    text = json.dumps(header, separators=(",", ":")).encode("utf-8")
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for b in blobs:
            f.write(b)


def load_safetensors(path):
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        begin, end = info["data_offsets"]
        a = np.frombuffer(data[8 + n + begin:8 + n + end], dtype=NUMPY[info["dtype"]])
        out[name] = torch.from_numpy(a.reshape(info["shape"]).copy())
    return out


def networks(dtype):
    actor = simba_torch.Actor(OBS, HIDDEN, 1, ACT).to(dtype)
    critic = simba_torch.Critic(OBS + ACT, HIDDEN, 2).to(dtype)
    return actor, critic


def outputs(actor, critic, obs, act, noise):
    with torch.no_grad():
        z = actor.encoder(obs)
        mean = actor.mean(z)
        raw = actor.log_std(z)
        log_std = simba_torch.LOG_STD_MIN + 0.5 * (
            simba_torch.LOG_STD_MAX - simba_torch.LOG_STD_MIN) * (1.0 + torch.tanh(raw))
        action, log_prob = actor(obs, noise)
        q = critic(torch.cat([obs, act], dim=1))
    return {"mean": mean, "log_std": log_std, "deterministic_action": torch.tanh(mean),
            "sampled_action": action, "log_prob": log_prob, "q": q}


def bound(name, dtype_name):
    """BOUND, but 1e-5 for the float32 sampled action: tanh(mean + exp(log_std) * noise) amplifies
    float32's rounding of log_std by std * noise (up to 6 here), and PyTorch's own float32 result
    lies 1.8e-6 from its float64 one on these weights (docs/weights.md#pytorch)."""
    if name == "sampled_action" and dtype_name == "float32":
        return 1e-5
    return BOUND[dtype_name]


def export(directory, dtype):
    torch.manual_seed(0)
    actor, critic = networks(dtype)
    with torch.no_grad():  # every tensor away from its initial value, so that a mixed-up name shows
        for module in (actor, critic):
            for name, p in module.named_parameters():
                if not name.endswith(".weight") or p.dim() == 1:
                    p.add_(0.2 * torch.randn_like(p))
    obs = torch.randn(BATCH, OBS, dtype=dtype)
    act = torch.rand(BATCH, ACT, dtype=dtype) * 2 - 1
    noise = torch.randn(BATCH, ACT, dtype=dtype)
    save_safetensors(os.path.join(directory, "torch_actor.safetensors"), actor.state_dict(),
                     {"format": "pt"})
    save_safetensors(os.path.join(directory, "torch_critic.safetensors"), critic.state_dict(),
                     {"format": "pt"})
    io = {"obs": obs, "act": act, "noise": noise}
    io.update(outputs(actor, critic, obs, act, noise))
    save_safetensors(os.path.join(directory, "torch_io.safetensors"), io)


def check(directory, dtype):
    actor, critic = networks(dtype)
    actor.load_state_dict(load_safetensors(os.path.join(directory, "simba_actor.safetensors")),
                          strict=True)
    critic.load_state_dict(load_safetensors(os.path.join(directory, "simba_critic.safetensors")),
                           strict=True)
    io = load_safetensors(os.path.join(directory, "simba_io.safetensors"))
    ours = outputs(actor, critic, io["obs"], io["act"], io["noise"])
    failed = False
    for name, value in ours.items():
        ref = io[name]
        err = float((value - ref).abs().max() / ref.abs().max())
        failed |= err > bound(name, dtype_name(dtype))
        print(f"simba->torch {dtype_name(dtype)} {name} {err:.3e}")
    return 1 if failed else 0


def dtype_name(dtype):
    return "float64" if dtype == torch.float64 else "float32"


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("export", "check") or sys.argv[3] not in BOUND:
        print(__doc__, file=sys.stderr)
        return 2
    dtype = torch.float64 if sys.argv[3] == "float64" else torch.float32
    torch.set_num_threads(1)
    if sys.argv[1] == "export":
        export(sys.argv[2], dtype)
        return 0
    return check(sys.argv[2], dtype)


if __name__ == "__main__":
    sys.exit(main())
