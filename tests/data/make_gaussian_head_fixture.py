#!/usr/bin/python3
"""Writes gaussian_head_fixture.txt: PyTorch's log-density of given actions under a tanh-squashed
diagonal Gaussian (torch.distributions: Normal + TanhTransform) and its gradients, for the
GaussianPolicyHead test (tests/agents/gaussian_policy_head_test.cpp).

Regenerate (Debian's python3-torch, float64 throughout):
    /usr/bin/python3 tests/data/make_gaussian_head_fixture.py > tests/data/gaussian_head_fixture.txt

Layout: one matrix per line, "name rows cols v0 v1 ...", values column-major (Eigen's order),
%.17g. Matrices are features x batch like the library's: z is input_dim x B, action A x B.
The head: mean = Wm z + bm, raw = Ws z + bs, log_std = -10 + 6 (1 + tanh(raw)), std = exp(log_std),
log_prob(a) = sum over actions of log N(atanh(a); mean, std) - log|d tanh/dx| (1 x B), and the
Gaussian entropy sum(log_std) + A/2 log(2 pi e). Gradients are of sum(log_prob) and of
sum(entropy) with respect to z and the four parameters.
"""
import math

import torch
from torch.distributions import Normal, TransformedDistribution
from torch.distributions.transforms import TanhTransform

torch.set_default_dtype(torch.float64)

# input_dim 3, action_dim 2, batch 4
Wm = torch.tensor([[0.4, -0.7, 0.2], [0.1, 0.3, -0.5]], requires_grad=True)
bm = torch.tensor([[0.05], [-0.15]], requires_grad=True)
Ws = torch.tensor([[-0.3, 0.2, 0.6], [0.5, -0.4, 0.1]], requires_grad=True)
bs = torch.tensor([[0.6], [0.5]], requires_grad=True)
z = torch.tensor([[0.9, -1.2, 0.3, 0.0], [0.5, 0.8, -0.6, 1.1], [-0.4, 0.2, 1.5, -0.9]],
                 requires_grad=True)
action = torch.tensor([[0.3, -0.8, 0.95, -0.999], [-0.1, 0.6, -0.97, 0.5]])

mean = Wm @ z + bm
log_std = -10.0 + 6.0 * (1.0 + torch.tanh(Ws @ z + bs))
std = torch.exp(log_std)
squashed = TransformedDistribution(Normal(mean, std), [TanhTransform()])
log_prob = squashed.log_prob(action).sum(dim=0, keepdim=True)
entropy = Normal(mean, std).entropy().sum(dim=0, keepdim=True)
unsquashed_log_prob = Normal(mean, std).log_prob(action).sum(dim=0, keepdim=True)

tensors = {"Wm": Wm, "bm": bm, "Ws": Ws, "bs": bs, "z": z}
grads_lp = torch.autograd.grad(log_prob.sum(), list(tensors.values()), retain_graph=True)
grads_h = torch.autograd.grad(entropy.sum(), list(tensors.values()), allow_unused=True)


def emit(name, m):
    m = m.detach()
    values = m.t().reshape(-1).tolist()  # column-major
    print(name, m.shape[0], m.shape[1], " ".join("%.17g" % v for v in values))


for name, t in tensors.items():
    emit(name, t)
emit("action", action)
emit("log_prob", log_prob)
emit("entropy", entropy)
emit("unsquashed_log_prob", unsquashed_log_prob)
for name, t, g in zip(tensors.keys(), tensors.values(), grads_lp):
    emit("dlog_prob_d" + name, g)
for name, t, g in zip(tensors.keys(), tensors.values(), grads_h):
    emit("dentropy_d" + name, g if g is not None else torch.zeros_like(t))
