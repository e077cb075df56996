#!/usr/bin/python3
"""Writes simbav2_fixture.txt: an independent PyTorch (float64, autograd) implementation of
SimbaV2's actor, critic and critic loss, written from /work/shared/REFERENCE_V2.md's formulas, with
fixed weights and inputs, for tests/agents/v2_torch_agreement_test.cpp.

Regenerate (Debian's python3-torch, float64 throughout):
    /usr/bin/python3 tests/data/make_simbav2_fixture.py > tests/data/simbav2_fixture.txt

Layout: one matrix per line, "name rows cols v0 v1 ...", values column-major (Eigen's order),
%.17g. Matrices are features x batch like the library's. Parameters are named
"<net>/<the library's group name>" (net: actor, critic0, critic1, target0, target1), weights
out x in. Sizes: observation 3, action 2, hidden 8 (expansion 4), actor 1 block, critics 2 blocks,
batch 4, 101 atoms on [-5, 5].

Written:
  inputs:  obs, noise, action, critic_input = [obs; action], next_obs, next_noise, reward,
           terminated, log_alpha, gamma, and the upstream gradients of the two scalar losses;
  actor:   actor.features (the encoder's z), actor.mean, actor.log_std, actor.pre_tanh,
           actor.action, actor.log_prob, actor.deterministic = tanh(mean); the gradients of
           L_actor = sum(up_action * action) + sum(up_log_prob * log_prob) wrt every actor
           parameter ("actor.grad/<group>") and wrt obs ("actor.grad_input");
  critic:  critic0 at critic_input: critic.features, critic.log_probs, critic.q; the gradients of
           L_critic = sum(up_log_probs * log_probs) + sum(up_q * Q) ("critic.grad/<group>",
           "critic.grad_input");
  loss:    the full critic loss of two critics as the agent computes it (REFERENCE_V2.md,
           "Update", critic): a' = actor sample at next_obs with next_noise, target atoms
           clip(r + gamma (1 - terminated) (z - alpha log pi(a'|s')), -5, 5), the probabilities of
           the target critic with the lower expected Q per sample (ties: the first), the C51
           projection, loss = CE(critic0) + CE(critic1) averaged over the batch: loss.next_log_prob,
           loss.target_q0/1, loss.projected, loss.value, and its gradients wrt both online critics'
           parameters ("loss.grad0/<group>", "loss.grad1/<group>").
"""
import math

import torch

torch.set_default_dtype(torch.float64)

OBS, ACT, HIDDEN, EXPANSION, BATCH = 3, 2, 8, 4, 4
ACTOR_BLOCKS, CRITIC_BLOCKS = 1, 2
ATOMS, V_MIN, V_MAX = 101, -5.0, 5.0
EPS = 1e-8
SHIFT = 3.0

gen = torch.Generator().manual_seed(20250101)


def randn(*shape):
    return torch.randn(*shape, generator=gen, dtype=torch.float64)


def uniform(*shape):  # in [-1, 1)
    return 2.0 * torch.rand(*shape, generator=gen, dtype=torch.float64) - 1.0


# ------------------------------------------------------------------------------------ maths

def n(x):
    """x / max(||x||_2, 1e-8) per column (sample)."""
    return x / torch.clamp(torch.linalg.norm(x, dim=0, keepdim=True), min=EPS)


def scaler(s, init, scale, x):
    """Scaler: y = s * (init / scale) * x, s stored (dim x 1)."""
    return s * (init / scale) * x


def encoder(p, prefix, x, blocks):
    h = HIDDEN
    shifted = torch.cat([x, torch.full((1, x.shape[1]), SHIFT)], dim=0)
    xs = n(shifted)
    s = math.sqrt(2.0 / h)
    z = n(scaler(p[prefix + ".embed.scaler.value"], s, s, p[prefix + ".embed.dense.weight"] @ xs))
    for b in range(blocks):
        q = "%s.block%d" % (prefix, b)
        s1 = math.sqrt(2.0 / h) / math.sqrt(EXPANSION)
        u = torch.relu(scaler(p[q + ".scaler.value"], s1, s1, p[q + ".fc1.weight"] @ z)) + 1e-8
        v = n(p[q + ".fc2.weight"] @ u)
        a_init, a_scale = 1.0 / (blocks + 1), 1.0 / math.sqrt(h)
        z = n(z + scaler(p[q + ".alpha.value"], a_init, a_scale, v - z))
    return z


def branch(p, prefix, z):
    """W2 (Scaler(W1 z)) + b, scaler init = scale = 1."""
    return p[prefix + ".w2.weight"] @ scaler(p[prefix + ".scaler.value"], 1.0, 1.0,
                                             p[prefix + ".w1.weight"] @ z) + p[prefix + ".bias"]


def actor(p, obs, noise):
    z = encoder(p, "actor.encoder", obs, ACTOR_BLOCKS)
    mean = branch(p, "actor.head.mean", z)
    raw = branch(p, "actor.head.log_std", z)
    log_std = -10.0 + 12.0 * 0.5 * (1.0 + torch.tanh(raw))
    std = torch.exp(log_std)
    x = mean + std * noise
    action = torch.tanh(x)
    log_normal = -0.5 * ((x - mean) / std) ** 2 - log_std - 0.5 * math.log(2.0 * math.pi)
    softplus = torch.logaddexp(torch.zeros_like(x), -2.0 * x)  # log(1 + exp(-2x)), exact
    log_prob = (log_normal - 2.0 * (math.log(2.0) - x - softplus)).sum(dim=0, keepdim=True)
    return dict(features=z, mean=mean, log_std=log_std, pre_tanh=x, action=action,
                log_prob=log_prob, deterministic=torch.tanh(mean))


SUPPORT = torch.linspace(V_MIN, V_MAX, ATOMS).reshape(ATOMS, 1)


def critic(p, x):
    z = encoder(p, "critic.encoder", x, CRITIC_BLOCKS)
    logits = branch(p, "critic.head", z)
    log_probs = torch.log_softmax(logits, dim=0)
    q = (torch.exp(log_probs) * SUPPORT).sum(dim=0, keepdim=True)
    return dict(features=z, log_probs=log_probs, q=q)


def project(probs, reward, terminated, entropy, gamma):
    """C51: atom j's mass at b = (T_j - min) / dz to floor(b), ceil(b) linearly, all of it to
    floor(b) when floor == ceil."""
    dz = (V_MAX - V_MIN) / (ATOMS - 1)
    t = torch.clamp(reward + gamma * (1.0 - terminated) * (SUPPORT - entropy), V_MIN, V_MAX)
    b = (t - V_MIN) / dz
    lo, hi = torch.floor(b), torch.ceil(b)
    out = torch.zeros(ATOMS, probs.shape[1])
    for j in range(probs.shape[1]):
        for i in range(ATOMS):
            l, u, m = int(lo[i, j]), int(hi[i, j]), probs[i, j]
            if l == u:
                out[l, j] += m
            else:
                out[l, j] += m * (hi[i, j] - b[i, j])
                out[u, j] += m * (b[i, j] - lo[i, j])
    return out


# ------------------------------------------------------------------------------------ weights

def encoder_shapes(prefix, input_dim, blocks):
    h, e = HIDDEN, HIDDEN * EXPANSION
    shapes = [(prefix + ".embed.dense.weight", (h, input_dim + 1), "dense"),
              (prefix + ".embed.scaler.value", (h, 1), math.sqrt(2.0 / h))]
    for b in range(blocks):
        q = "%s.block%d" % (prefix, b)
        shapes += [(q + ".fc1.weight", (e, h), "dense"),
                   (q + ".scaler.value", (e, 1), math.sqrt(2.0 / h) / math.sqrt(EXPANSION)),
                   (q + ".fc2.weight", (h, e), "dense"),
                   (q + ".alpha.value", (h, 1), 1.0 / math.sqrt(h))]
    return shapes


def branch_shapes(prefix, out):
    h = HIDDEN
    return [(prefix + ".w1.weight", (h, h), "dense"), (prefix + ".scaler.value", (h, 1), 1.0),
            (prefix + ".w2.weight", (out, h), "dense"), (prefix + ".bias", (out, 1), "bias")]


def make_params(shapes):
    """HyperDense weights: normal, rows scaled to unit norm (as after the projection); scalers:
    their stored scale times a factor in [0.7, 1.3); biases: 0.1 normal."""
    p = {}
    for name, shape, kind in shapes:
        if kind == "dense":
            w = randn(*shape)
            v = w / torch.linalg.norm(w, dim=1, keepdim=True)
        elif kind == "bias":
            v = 0.1 * randn(*shape)
        else:
            v = kind * (1.0 + 0.3 * uniform(*shape))
        p[name] = v.clone().requires_grad_(True)
    return p


ACTOR_SHAPES = (encoder_shapes("actor.encoder", OBS, ACTOR_BLOCKS) +
                branch_shapes("actor.head.mean", ACT) + branch_shapes("actor.head.log_std", ACT))
CRITIC_SHAPES = (encoder_shapes("critic.encoder", OBS + ACT, CRITIC_BLOCKS) +
                 branch_shapes("critic.head", ATOMS))
nets = {"actor": make_params(ACTOR_SHAPES)}
for net in ("critic0", "critic1", "target0", "target1"):
    nets[net] = make_params(CRITIC_SHAPES)

# ------------------------------------------------------------------------------------ inputs

obs = randn(OBS, BATCH)
noise = randn(ACT, BATCH)
action = torch.tanh(randn(ACT, BATCH))
critic_input = torch.cat([obs, action], dim=0)
next_obs = randn(OBS, BATCH)
next_noise = randn(ACT, BATCH)
reward = torch.tensor([[0.3, -0.7, 4.8, -4.9]])  # the last two clip the target atoms
terminated = torch.tensor([[0.0, 1.0, 0.0, 0.0]])
log_alpha = torch.tensor([[math.log(0.2)]])
gamma = torch.tensor([[0.99]])
up_action = randn(ACT, BATCH)
up_log_prob = randn(1, BATCH)
up_log_probs = 0.1 * randn(ATOMS, BATCH)
up_q = randn(1, BATCH)

out = {}

# ------------------------------------------------------------------------------------ actor

obs_v = obs.clone().requires_grad_(True)
a = actor(nets["actor"], obs_v, noise)
for k, v in a.items():
    out["actor." + k] = v
loss_actor = (up_action * a["action"]).sum() + (up_log_prob * a["log_prob"]).sum()
names = list(nets["actor"].keys())
grads = torch.autograd.grad(loss_actor, [nets["actor"][k] for k in names] + [obs_v])
for k, g in zip(names, grads):
    out["actor.grad/" + k] = g
out["actor.grad_input"] = grads[-1]

# ------------------------------------------------------------------------------------ critic

x_v = critic_input.clone().requires_grad_(True)
c = critic(nets["critic0"], x_v)
for k, v in c.items():
    out["critic." + k] = v
loss_critic = (up_log_probs * c["log_probs"]).sum() + (up_q * c["q"]).sum()
names = list(nets["critic0"].keys())
grads = torch.autograd.grad(loss_critic, [nets["critic0"][k] for k in names] + [x_v])
for k, g in zip(names, grads):
    out["critic.grad/" + k] = g
out["critic.grad_input"] = grads[-1]

# ------------------------------------------------------------------------------------ critic loss

with torch.no_grad():
    alpha = torch.exp(log_alpha)
    na = actor(nets["actor"], next_obs, next_noise)
    target_in = torch.cat([next_obs, na["action"]], dim=0)
    t0, t1 = critic(nets["target0"], target_in), critic(nets["target1"], target_in)
    lower1 = t1["q"] < t0["q"]  # ties: the first
    target_probs = torch.where(lower1, torch.exp(t1["log_probs"]), torch.exp(t0["log_probs"]))
    projected = project(target_probs, reward, terminated, alpha * na["log_prob"], gamma)
online = [critic(nets[k], critic_input) for k in ("critic0", "critic1")]
loss = sum(-(projected * o["log_probs"]).sum(dim=0).mean() for o in online)
out["loss.next_log_prob"] = na["log_prob"]
out["loss.target_q0"] = t0["q"]
out["loss.target_q1"] = t1["q"]
out["loss.projected"] = projected
out["loss.value"] = loss.reshape(1, 1)
for i, net in enumerate(("critic0", "critic1")):
    names = list(nets[net].keys())
    grads = torch.autograd.grad(loss, [nets[net][k] for k in names], retain_graph=True)
    for k, g in zip(names, grads):
        out["loss.grad%d/%s" % (i, k)] = g

# ------------------------------------------------------------------------------------ output


def emit(name, m):
    m = m.detach()
    values = m.t().reshape(-1).tolist()  # column-major
    print(name, m.shape[0], m.shape[1], " ".join("%.17g" % v for v in values))


for net, p in nets.items():
    for k, v in p.items():
        emit(net + "/" + k, v)
for name, v in [("obs", obs), ("noise", noise), ("action", action), ("critic_input", critic_input),
                ("next_obs", next_obs), ("next_noise", next_noise), ("reward", reward),
                ("terminated", terminated), ("log_alpha", log_alpha), ("gamma", gamma),
                ("up_action", up_action), ("up_log_prob", up_log_prob),
                ("up_log_probs", up_log_probs), ("up_q", up_q)]:
    emit(name, v)
for k, v in out.items():
    emit(k, v)
