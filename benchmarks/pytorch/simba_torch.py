#!/usr/bin/python3
"""The networks and the SAC update of the simba benchmarks, in PyTorch, timed the same way.

Written for Debian's python3-torch 1.13 (run with /usr/bin/python3). Same shapes as
benchmarks/bench_networks.cpp and bench_sac.cpp, same item names (<case>/<item>/threads:<n>), so
benchmarks/compare.py can put the two side by side:

  critic91   SimbaEncoder(91, 512, 2 blocks) + ValueHead
  critic261  SimbaEncoder(261, 512, 2 blocks) + ValueHead
  actor91    SimbaEncoder(91, 128, 1 block) + TanhGaussianHead(6 actions)
  tiny4      SimbaEncoder(4, 64, 1 block) + ValueHead
  sac_paper  SAC update, obs 85, act 6, actor h 128 / 1 block, critic h 512 / 2 blocks, 1 critic
  sac_small  SAC update, obs 3, act 1, actor and critic h 64 / 1 block, 1 critic
  v2critic91   SimbaV2Critic(91, 512, 2 blocks), 101 atoms (simbav2_torch.py): cross-entropy
               against a fixed target, Adam + the hyperspherical projection
  v2critic261  the same with input 261

Items: predict (inference mode), forward (building the autograd graph), fwd_bwd (zero_grad with
set_to_none, forward, loss, backward), adamw (optimizer.step()), fwd_bwd_adamw, update (SAC).
Batch 256, float32, LayerNorm eps 1e-6. Each item runs once to warm up, then repeatedly until
--min-time seconds have passed; the reported time is the mean per iteration of that run (what
Google Benchmark reports); the process CPU time per iteration is recorded too.

The SAC update follows the library's order: (1) actor loss with the pre-update critic (the critic's
weights are not differentiated: torch.autograd.grad with respect to the actor's parameters only),
(2) temperature, (3) critic with targets from the updated actor and temperature, (4) Polyak
update of the target critic (torch._foreach_mul_ / _foreach_add_).

--bf16 runs the same items (and names) with mixed precision as PyTorch users write it: every
forward and loss under torch.autocast("cpu", dtype=torch.bfloat16) (linear/matmul in bf16 with f32
accumulation; autocast keeps its f32 ops in f32), backward and the optimiser steps outside it on
the f32 master weights and gradients, as usual. The SAC update puts the actor's forward and loss,
the target computation and the critic's forward and loss under it; the temperature step and the
Polyak update stay f32. Not with --latency or --scaling (refused), and the SimbaV2 items
(v2critic*, simbav2_torch.py) are skipped under it rather than reported as bf16.
benchmarks/compare.py's torch-bf16 column runs this.

--latency times benchmarks/bench_latency.cpp's items instead: one observation (batch 1) per call,
  latency_paper  obs 85, act 6, actor h 128 / 1 block, critic h 512 / 2 blocks
  latency_small  obs 3, act 1, actor and critic h 64 / 1 block
  act_deterministic  tanh(mean(actor((obs - mean) * inv_std))), the observation normalised as
                     RSNorm does
  act_stochastic     the same with a tanh-Gaussian sample (torch.randn_like noise)
  actor              the actor alone on a normalised observation: tanh(mean)
  critic             one critic alone: Q(s, a) on one (obs, action) row
each in four modes, named <case>/<item>/<mode>/threads:<n>:
  eager            the modules called as they are (autograd records, as in training code)
  eager_inference  the same under torch.inference_mode()
  script           torch.jit.freeze(torch.jit.script(module.eval())) under inference_mode
  trace            torch.jit.freeze(torch.jit.trace(module.eval(), example)) under inference_mode
The inference_mode context is entered once around the timing loop, not per call (the cheapest
way to use it); the TorchScript modules get 50 warm-up calls (the profiling executor optimises
after the first few).
"""

import argparse
import json
import math
import re
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

import simbav2_torch

BATCH = 256
LOG_STD_MIN, LOG_STD_MAX = -10.0, 2.0
BF16 = False  # --bf16: forwards and losses under amp() (bf16 autocast); set once in main()


def amp():
    """The context every forward and loss runs in: bf16 autocast with --bf16, a no-op otherwise
    (enabled=False), so the f32 items are timed exactly as without the option."""
    return torch.autocast("cpu", dtype=torch.bfloat16, enabled=BF16)


class LayerNorm(nn.LayerNorm):
    """nn.LayerNorm, computed in f32 under autocast. torch 1.13's CPU autocast does not list
    layer_norm, so a bf16 input (a Linear's output) meets the f32 weight and layer_norm raises
    "expected scalar type BFloat16 but found Float"; casting the input to f32 is the policy CUDA
    autocast (and later CPU autocast) applies to layer_norm. Without autocast: nn.LayerNorm."""

    def forward(self, x):
        return super().forward(x.float() if torch.is_autocast_cpu_enabled() else x)


class ResidualBlock(nn.Module):
    """y = x + fc2(relu(fc1(ln(x)))), fc1: h -> 4h, fc2: 4h -> h, He-normal (truncated) init."""

    def __init__(self, hidden, expansion=4):
        super().__init__()
        self.ln = LayerNorm(hidden, eps=1e-6)
        self.fc1 = nn.Linear(hidden, expansion * hidden)
        self.fc2 = nn.Linear(expansion * hidden, hidden)
        for fc in (self.fc1, self.fc2):
            nn.init.trunc_normal_(fc.weight, std=math.sqrt(2.0 / fc.in_features),
                                  a=-2.0 * math.sqrt(2.0 / fc.in_features),
                                  b=2.0 * math.sqrt(2.0 / fc.in_features))
            nn.init.zeros_(fc.bias)

    def forward(self, x):
        return x + self.fc2(F.relu(self.fc1(self.ln(x))))


class SimbaEncoder(nn.Module):
    """Linear(d_in, h) -> blocks x ResidualBlock(h) -> LayerNorm(h)."""

    def __init__(self, d_in, hidden, blocks):
        super().__init__()
        self.embed = nn.Linear(d_in, hidden)
        nn.init.orthogonal_(self.embed.weight)
        nn.init.zeros_(self.embed.bias)
        self.blocks = nn.Sequential(*[ResidualBlock(hidden) for _ in range(blocks)])
        self.ln = LayerNorm(hidden, eps=1e-6)

    def forward(self, x):
        return self.ln(self.blocks(self.embed(x)))


def orthogonal_linear(d_in, d_out):
    layer = nn.Linear(d_in, d_out)
    nn.init.orthogonal_(layer.weight)
    nn.init.zeros_(layer.bias)
    return layer


class Critic(nn.Module):
    def __init__(self, d_in, hidden, blocks):
        super().__init__()
        self.encoder = SimbaEncoder(d_in, hidden, blocks)
        self.head = orthogonal_linear(hidden, 1)

    def forward(self, x):
        return self.head(self.encoder(x))


class Actor(nn.Module):
    """SimbaEncoder + tanh-squashed diagonal Gaussian with caller-given noise."""

    def __init__(self, d_in, hidden, blocks, act_dim):
        super().__init__()
        self.encoder = SimbaEncoder(d_in, hidden, blocks)
        self.mean = orthogonal_linear(hidden, act_dim)
        self.log_std = orthogonal_linear(hidden, act_dim)

    def forward(self, obs, noise):
        z = self.encoder(obs)
        mean = self.mean(z)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (1.0 + torch.tanh(self.log_std(z)))
        x = mean + log_std.exp() * noise
        action = torch.tanh(x)
        log_prob = (-0.5 * noise.square() - log_std - 0.5 * math.log(2.0 * math.pi)
                    - 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x))).sum(-1, keepdim=True)
        return action, log_prob


def adamw(params, foreach):
    return torch.optim.AdamW(params, lr=1e-4, betas=(0.9, 0.999), eps=1e-8, weight_decay=1e-2,
                             foreach=foreach)


def generator(seed):
    g = torch.Generator()
    g.manual_seed(seed)
    return g


def randn(*shape, seed):
    return torch.randn(*shape, generator=generator(seed))


def critic_items(d_in, hidden, blocks, foreach):
    net = Critic(d_in, hidden, blocks)
    opt = adamw(net.parameters(), foreach)
    x, y = randn(BATCH, d_in, seed=2), randn(BATCH, 1, seed=3)

    def predict():
        with torch.inference_mode(), amp():
            net(x)

    def forward():
        with amp():
            net(x)

    def fwd_bwd():
        opt.zero_grad(set_to_none=True)
        with amp():
            loss = (net(x) - y).square().mean()
        loss.backward()

    def fwd_bwd_adamw():
        fwd_bwd()
        opt.step()

    fwd_bwd()  # creates the gradients adamw() steps with
    return {"predict": predict, "forward": forward, "fwd_bwd": fwd_bwd, "adamw": opt.step,
            "fwd_bwd_adamw": fwd_bwd_adamw}


def actor_items(d_in, hidden, blocks, act_dim, foreach):
    net = Actor(d_in, hidden, blocks, act_dim)
    opt = adamw(net.parameters(), foreach)
    x, noise, w = randn(BATCH, d_in, seed=5), randn(BATCH, act_dim, seed=6), randn(BATCH, act_dim, seed=7)
    alpha = 0.01

    def predict():
        with torch.inference_mode(), amp():
            net(x, noise)

    def forward():
        with amp():
            net(x, noise)

    def fwd_bwd():
        opt.zero_grad(set_to_none=True)
        with amp():
            action, log_prob = net(x, noise)
            loss = (alpha * log_prob.squeeze(-1) - (action * w).sum(-1)).mean()
        loss.backward()

    def fwd_bwd_adamw():
        fwd_bwd()
        opt.step()

    fwd_bwd()
    return {"predict": predict, "forward": forward, "fwd_bwd": fwd_bwd, "adamw": opt.step,
            "fwd_bwd_adamw": fwd_bwd_adamw}


class Sac:
    """SAC with one critic, the library's defaults (lr 1e-4, wd 1e-2, alpha_0 0.01, tau 5e-3)."""

    def __init__(self, obs_dim, act_dim, actor_hidden, actor_blocks, critic_hidden, critic_blocks,
                 foreach):
        self.actor = Actor(obs_dim, actor_hidden, actor_blocks, act_dim)
        self.critic = Critic(obs_dim + act_dim, critic_hidden, critic_blocks)
        self.target = Critic(obs_dim + act_dim, critic_hidden, critic_blocks)
        self.target.load_state_dict(self.critic.state_dict())
        for p in self.target.parameters():
            p.requires_grad_(False)
        self.log_alpha = torch.tensor([math.log(0.01)], requires_grad=True)
        self.actor_params = list(self.actor.parameters())
        self.critic_params = list(self.critic.parameters())
        self.target_params = list(self.target.parameters())
        self.actor_opt = adamw(self.actor_params, foreach)
        self.critic_opt = adamw(self.critic_params, foreach)
        self.temp_opt = torch.optim.AdamW([self.log_alpha], lr=1e-4, weight_decay=0.0)
        self.obs_mean = torch.zeros(obs_dim)
        self.obs_inv_std = torch.ones(obs_dim)
        self.act_dim = act_dim
        self.target_entropy = -0.5 * act_dim
        self.gamma, self.tau = 0.99, 5e-3

    def update(self, obs, action, reward, next_obs, terminated):
        obs_n = (obs - self.obs_mean) * self.obs_inv_std
        next_n = (next_obs - self.obs_mean) * self.obs_inv_std
        noise = torch.randn(obs.shape[0], self.act_dim)
        next_noise = torch.randn(obs.shape[0], self.act_dim)

        # (1) actor, with the pre-update critic; only the actor's parameters are differentiated.
        alpha = self.log_alpha.detach().exp()
        with amp():
            a, log_prob = self.actor(obs_n, noise)
            q = self.critic(torch.cat([obs_n, a], 1))
            actor_loss = (alpha * log_prob - q).mean()
        grads = torch.autograd.grad(actor_loss, self.actor_params)
        for p, g in zip(self.actor_params, grads):
            p.grad = g
        self.actor_opt.step()
        entropy = -log_prob.detach().float().mean()

        # (2) temperature.
        self.temp_opt.zero_grad(set_to_none=True)
        (self.log_alpha.exp() * (entropy - self.target_entropy)).sum().backward()
        self.temp_opt.step()

        # (3) critic, with targets from the updated actor and temperature.
        with torch.no_grad(), amp():
            alpha = self.log_alpha.exp()
            next_a, next_log_prob = self.actor(next_n, next_noise)
            q_next = self.target(torch.cat([next_n, next_a], 1))
            y = reward + self.gamma * (1.0 - terminated) * (q_next - alpha * next_log_prob)
        with amp():
            q = self.critic(torch.cat([obs_n, action], 1))
            critic_loss = (q - y).square().mean()
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()

        # (4) Polyak update of the target.
        with torch.no_grad():
            torch._foreach_mul_(self.target_params, 1.0 - self.tau)
            torch._foreach_add_(self.target_params, self.critic_params, alpha=self.tau)
        return critic_loss.detach()


def sac_items(obs_dim, act_dim, actor_hidden, actor_blocks, critic_hidden, critic_blocks, foreach):
    sac = Sac(obs_dim, act_dim, actor_hidden, actor_blocks, critic_hidden, critic_blocks, foreach)
    obs, next_obs = randn(BATCH, obs_dim, seed=21), randn(BATCH, obs_dim, seed=22)
    action = torch.rand(BATCH, act_dim, generator=generator(23)) * 2.0 - 1.0
    reward, terminated = randn(BATCH, 1, seed=24), torch.zeros(BATCH, 1)
    return {"update": lambda: sac.update(obs, action, reward, next_obs, terminated)}


class ActDeterministic(nn.Module):
    """Sac::act(obs, deterministic=true): RSNorm-normalised observation -> tanh(mean)."""

    def __init__(self, actor, obs_dim):
        super().__init__()
        self.encoder, self.mean = actor.encoder, actor.mean
        self.register_buffer("obs_mean", 0.1 * torch.randn(obs_dim, generator=generator(41)))
        self.register_buffer("obs_inv_std", 1.0 + 0.1 * torch.rand(obs_dim, generator=generator(42)))

    def forward(self, obs):
        z = self.encoder((obs - self.obs_mean) * self.obs_inv_std)
        return torch.tanh(self.mean(z))


class ActStochastic(nn.Module):
    """Sac::act(obs, deterministic=false): a tanh-Gaussian sample, noise from torch's generator."""

    def __init__(self, actor, obs_dim):
        super().__init__()
        self.encoder, self.mean, self.log_std = actor.encoder, actor.mean, actor.log_std
        self.register_buffer("obs_mean", 0.1 * torch.randn(obs_dim, generator=generator(41)))
        self.register_buffer("obs_inv_std", 1.0 + 0.1 * torch.rand(obs_dim, generator=generator(42)))

    def forward(self, obs):
        z = self.encoder((obs - self.obs_mean) * self.obs_inv_std)
        mean = self.mean(z)
        # LOG_STD_MIN + (LOG_STD_MAX - LOG_STD_MIN) / 2 * (1 + tanh(raw)), written out for TorchScript
        log_std = -10.0 + 6.0 * (1.0 + torch.tanh(self.log_std(z)))
        return torch.tanh(mean + log_std.exp() * torch.randn_like(mean))


class ActorDeterministic(nn.Module):
    """The actor alone on a normalised observation: tanh(mean)."""

    def __init__(self, actor):
        super().__init__()
        self.encoder, self.mean = actor.encoder, actor.mean

    def forward(self, obs_n):
        return torch.tanh(self.mean(self.encoder(obs_n)))


LATENCY_MODES = ("eager", "eager_inference", "script", "trace")


def latency_items(obs_dim, act_dim, actor_hidden, actor_blocks, critic_hidden, critic_blocks):
    """{item: {mode: (fn, inference)}} at batch 1; `inference`: run the loop in inference_mode."""
    actor = Actor(obs_dim, actor_hidden, actor_blocks, act_dim)
    critic = Critic(obs_dim + act_dim, critic_hidden, critic_blocks)
    obs = randn(1, obs_dim, seed=43)
    obs_action = torch.cat([randn(1, obs_dim, seed=44),
                            torch.rand(1, act_dim, generator=generator(45)) * 2.0 - 1.0], 1)
    modules = {"act_deterministic": (ActDeterministic(actor, obs_dim), obs),
               "act_stochastic": (ActStochastic(actor, obs_dim), obs),
               "actor": (ActorDeterministic(actor), obs),
               "critic": (critic, obs_action)}
    items = {}
    for item, (module, x) in modules.items():
        module.eval()
        with torch.inference_mode():
            script = torch.jit.freeze(torch.jit.script(module))
            trace = torch.jit.freeze(torch.jit.trace(module, (x,), check_trace=False))
            for compiled in (script, trace):
                for _ in range(50):
                    compiled(x)
        items[item] = {"eager": (lambda m=module, x=x: m(x), False),
                       "eager_inference": (lambda m=module, x=x: m(x), True),
                       "script": (lambda m=script, x=x: m(x), True),
                       "trace": (lambda m=trace, x=x: m(x), True)}
    return items


LATENCY_CASES = {
    "latency_paper": lambda: latency_items(85, 6, 128, 1, 512, 2),
    "latency_small": lambda: latency_items(3, 1, 64, 1, 64, 1),
}


def scaling_item(width, batch):
    """Critic fwd_bwd (d_in 91, 2 blocks) at another width and batch, for benchmarks/scaling.sh."""
    net = Critic(91, width, 2)
    x, y = randn(batch, 91, seed=2), randn(batch, 1, seed=3)

    def fwd_bwd():
        for p in net.parameters():
            p.grad = None
        ((net(x) - y).square().mean()).backward()

    return fwd_bwd


# The shapes of bench_scaling.cpp: widths at batch 256, batches at width 512.
SCALING_SHAPES = sorted({(w, 256) for w in (64, 128, 256, 512, 1024)} |
                        {(512, b) for b in (32, 64, 128, 256, 512, 1024)})

CASES = {
    "critic91": lambda fe: critic_items(91, 512, 2, fe),
    "critic261": lambda fe: critic_items(261, 512, 2, fe),
    "actor91": lambda fe: actor_items(91, 128, 1, 6, fe),
    "tiny4": lambda fe: critic_items(4, 64, 1, fe),
    "sac_paper": lambda fe: sac_items(85, 6, 128, 1, 512, 2, fe),
    "sac_small": lambda fe: sac_items(3, 1, 64, 1, 64, 1, fe),
    "v2critic91": lambda fe: simbav2_torch.v2critic_items(91, 512, 2, fe, randn, BATCH),
    "v2critic261": lambda fe: simbav2_torch.v2critic_items(261, 512, 2, fe, randn, BATCH),
}


def time_item(fn, min_time):
    """Mean wall and process-CPU seconds per call over a run of at least min_time seconds (wall),
    after one warm-up call."""
    fn()
    iterations, elapsed = 1, 0.0
    while True:
        start, start_cpu = time.perf_counter(), time.process_time()
        for _ in range(iterations):
            fn()
        elapsed = time.perf_counter() - start
        cpu = time.process_time() - start_cpu
        if elapsed >= min_time:
            return elapsed / iterations, cpu / iterations, iterations
        # Grow the count as Google Benchmark does: aim past min_time, at most 10x at once.
        iterations = max(iterations + 1,
                         int(iterations * min(10.0, 1.4 * min_time / max(elapsed, 1e-9))))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads")
    parser.add_argument("--filter", default=".", help="regex on <case>/<item>/threads:<n>")
    parser.add_argument("--min-time", type=float, default=0.5, help="seconds per item")
    parser.add_argument("--foreach", choices=["on", "off"], default="off",
                        help="AdamW foreach implementation (default off, torch 1.13's CPU default)")
    parser.add_argument("--json", help="write results here (default: stdout table only)")
    parser.add_argument("--scaling", action="store_true",
                        help="time critic_fwd_bwd/width:W/batch:B instead of the cases")
    parser.add_argument("--latency", action="store_true",
                        help="time the batch-1 items of bench_latency.cpp instead of the cases")
    parser.add_argument("--bf16", action="store_true",
                        help="forwards and losses under bf16 autocast (see the docstring)")
    parser.add_argument("--list", action="store_true", help="print the names and exit")
    args = parser.parse_args()
    if args.bf16 and (args.latency or args.scaling):
        parser.error("--bf16 applies to the network and SAC items only")
    global BF16
    BF16 = args.bf16

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    foreach = args.foreach == "on"
    pattern = re.compile(args.filter)
    results = []

    def record(name, fn, inference=False):
        if args.list:
            print(name)
            return
        if inference:
            with torch.inference_mode():
                seconds, cpu_seconds, iterations = time_item(fn, args.min_time)
        else:
            seconds, cpu_seconds, iterations = time_item(fn, args.min_time)
        results.append({"name": name, "real_time_ms": seconds * 1e3,
                        "cpu_time_ms": cpu_seconds * 1e3, "iterations": iterations})
        print(f"{name:40s} {seconds * 1e3:10.3f} ms {iterations:8d}", flush=True)

    for case, make in (LATENCY_CASES.items() if args.latency else []):
        items = None
        for item in ("act_deterministic", "act_stochastic", "actor", "critic"):
            for mode in LATENCY_MODES:
                name = f"{case}/{item}/{mode}/threads:{args.threads}"
                if not pattern.search(name):
                    continue
                if items is None:
                    items = make()
                fn, inference = items[item][mode]
                record(name, fn, inference)

    for width, batch in SCALING_SHAPES if args.scaling and not args.latency else []:
        name = f"critic_fwd_bwd/width:{width}/batch:{batch}/threads:{args.threads}"
        if pattern.search(name):
            record(name, scaling_item(width, batch))
    for case, make in ([] if args.scaling or args.latency else CASES.items()):
        items = None
        for item in ("predict", "forward", "fwd_bwd", "adamw", "fwd_bwd_adamw", "update"):
            name = f"{case}/{item}/threads:{args.threads}"
            if not pattern.search(name):
                continue
            if BF16 and case.startswith("v2"):
                continue  # simbav2_torch.py has no autocast: not timed rather than mislabelled
            if items is None:
                items = make(foreach)
            if item in items:
                record(name, items[item])
    if args.json:
        context = {"torch_version": torch.__version__, "threads": torch.get_num_threads(),
                   "foreach": foreach, "bf16_autocast": BF16, "config": torch.__config__.show()}
        with open(args.json, "w") as f:
            json.dump({"context": context, "benchmarks": results}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
