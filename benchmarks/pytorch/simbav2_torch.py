#!/usr/bin/python3
"""SimbaV2's distributional critic in PyTorch (float32), for the benchmarks (simba_torch.py's
v2critic91 / v2critic261 cases), written from /work/shared/REFERENCE_V2.md:

  n(x) = x / max(||x||_2, 1e-8) per sample (F.normalize)
  embed:  z = n(Scaler_h(HyperDense(d + 1, h) n([x ; 3])))            Scaler init = scale = sqrt(2/h)
  block:  u = ReLU(Scaler_4h(HyperDense(h, 4h) z)) + 1e-8             init = scale = sqrt(2/h)/2
          v = n(HyperDense(4h, h) u)
          z = n(z + a * (v - z))                                      a: init 1/(L+1), scale 1/sqrt(h)
  head:   logits = W2 (s * (W1 z)) + b, W1 h -> h, W2 h -> 101, s init = scale = 1
          log p = log_softmax(logits), Q = sum_j p_j z_j, z_j = linspace(-5, 5, 101)

HyperDense is nn.Linear without a bias, orthogonal init then rows (output units) to unit norm;
projection() re-normalises those rows in place after each optimiser step (torch._foreach_div_ of
the weights by their row norms). A Scaler stores s = scale and multiplies by s * (init / scale).
Adam (no weight decay), lr 1e-4. The same layers as include/simba/v2/ and
tests/data/make_simbav2_fixture.py (the float64 reference), in torch's batch x features layout.
"""

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

EPS = 1e-8
SHIFT = 3.0


def hyper_dense(d_in, d_out):
    layer = nn.Linear(d_in, d_out, bias=False)
    nn.init.orthogonal_(layer.weight)
    with torch.no_grad():
        layer.weight.div_(layer.weight.norm(dim=1, keepdim=True).clamp_min(EPS))
    return layer


class Scaler(nn.Module):
    def __init__(self, dim, init, scale):
        super().__init__()
        self.value = nn.Parameter(torch.full((dim,), float(scale)))
        self.factor = float(init) / float(scale)

    def forward(self, x):
        return x * (self.value * self.factor)


def n(x):
    return F.normalize(x, dim=-1, eps=EPS)


class HyperEmbedder(nn.Module):
    def __init__(self, d_in, hidden):
        super().__init__()
        self.dense = hyper_dense(d_in + 1, hidden)
        s = math.sqrt(2.0 / hidden)
        self.scaler = Scaler(hidden, s, s)

    def forward(self, x):
        shifted = torch.cat([x, torch.full((x.shape[0], 1), SHIFT, dtype=x.dtype)], 1)
        return n(self.scaler(self.dense(n(shifted))))


class HyperLerpBlock(nn.Module):
    def __init__(self, hidden, blocks, expansion=4):
        super().__init__()
        self.fc1 = hyper_dense(hidden, expansion * hidden)
        s1 = math.sqrt(2.0 / hidden) / math.sqrt(expansion)
        self.scaler = Scaler(expansion * hidden, s1, s1)
        self.fc2 = hyper_dense(expansion * hidden, hidden)
        self.alpha = Scaler(hidden, 1.0 / (blocks + 1), 1.0 / math.sqrt(hidden))

    def forward(self, z):
        u = F.relu(self.scaler(self.fc1(z))) + 1e-8
        v = n(self.fc2(u))
        return n(z + self.alpha(v - z))


class HyperHeadBranch(nn.Module):
    def __init__(self, hidden, out):
        super().__init__()
        self.w1 = hyper_dense(hidden, hidden)
        self.scaler = Scaler(hidden, 1.0, 1.0)
        self.w2 = hyper_dense(hidden, out)
        self.bias = nn.Parameter(torch.zeros(out))

    def forward(self, z):
        return self.w2(self.scaler(self.w1(z))) + self.bias


class SimbaV2Critic(nn.Module):
    """[obs ; action] -> (log p over 101 atoms, Q)."""

    def __init__(self, d_in, hidden, blocks, atoms=101, v_min=-5.0, v_max=5.0):
        super().__init__()
        self.embed = HyperEmbedder(d_in, hidden)
        self.blocks = nn.Sequential(*[HyperLerpBlock(hidden, blocks) for _ in range(blocks)])
        self.head = HyperHeadBranch(hidden, atoms)
        self.register_buffer("support", torch.linspace(v_min, v_max, atoms))
        self.hyper_weights = [m.weight for m in self.modules()
                              if isinstance(m, nn.Linear) and m.bias is None]

    def forward(self, x):
        log_p = F.log_softmax(self.head(self.blocks(self.embed(x))), dim=-1)
        q = (log_p.exp() * self.support).sum(-1, keepdim=True)
        return log_p, q

    @torch.no_grad()
    def project(self):
        """Every HyperDense row back to unit norm, one foreach division."""
        norms = [w.norm(dim=1, keepdim=True).clamp_min_(EPS) for w in self.hyper_weights]
        torch._foreach_div_(self.hyper_weights, norms)


def adam(params, foreach):
    return torch.optim.Adam(params, lr=1e-4, betas=(0.9, 0.999), eps=1e-8, weight_decay=0.0,
                            foreach=foreach)


def v2critic_items(d_in, hidden, blocks, foreach, randn, batch):
    """bench_networks.cpp's v2critic items: cross-entropy against a fixed target distribution;
    the adamw item and the training step include the projection."""
    net = SimbaV2Critic(d_in, hidden, blocks)
    opt = adam(net.parameters(), foreach)
    x = randn(batch, d_in, seed=2)
    target = F.softmax(randn(batch, 101, seed=3), dim=-1)

    def predict():
        with torch.inference_mode():
            net(x)

    def forward():
        net(x)

    def fwd_bwd():
        opt.zero_grad(set_to_none=True)
        log_p, _ = net(x)
        (-(target * log_p).sum(-1).mean()).backward()

    def step():
        opt.step()
        net.project()

    def fwd_bwd_adamw():
        fwd_bwd()
        step()

    fwd_bwd()
    return {"predict": predict, "forward": forward, "fwd_bwd": fwd_bwd, "adamw": step,
            "fwd_bwd_adamw": fwd_bwd_adamw}
