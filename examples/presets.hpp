// Training presets for the library's toy tasks, with the lab notes behind their numbers. Part of
// the examples, not of the library: simba_sac uses them, and they show what a recipe for a task
// holds. The agent's configuration is complete (every optional field resolved for the task).
//
//   EnvPreset p = env_preset("pendulum");   // network sizes, steps, warm-up, discount, ...
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "simba/rl/env_registry.hpp"
#include "simba/rl/sac_config.hpp"

namespace simba_examples {

// A training recipe for one task: the agent's configuration (networks, optimiser, critics, batch,
// warm-up, replay ratio) and the loop's length and evaluation schedule. Explicit command-line
// flags override these fields.
struct EnvPreset {
  std::string env;
  simba::SacConfig sac;
  std::int64_t steps = 0;
  std::int64_t eval_every = 0;
  std::int64_t eval_episodes = 10;
  // Reference returns for reports: what doing nothing scores and a strong reference (optimum or
  // published result), NaN when unknown.
  double zero_action_return = 0;
  double reference_return = 0;
};

// The preset of a task (std::invalid_argument for an unknown name). With paper_sizes the networks
// are the paper's (actor SimBa h=128 L=1, critic SimBa h=512 L=2) and the learning rates its 1e-4;
// otherwise smaller networks sized to finish in minutes on two cores.
inline EnvPreset env_preset(const std::string& name, bool paper_sizes = false) {
  const simba::AnyEnv env = simba::make_env(name);  // std::invalid_argument for an unknown name
  EnvPreset p;
  p.env = name;
  simba::SacConfig& c = p.sac;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  p.zero_action_return = nan;
  p.reference_return = nan;
  if (name == "pendulum") {
    // Measured (benchmarks/results/pendulum_preset/README.md): about 45 s of one core for 20k
    // steps, final evaluation -137 to -172 over seeds 0-3. A critic of width 128 learns as well but
    // costs 2.5 times as much.
    c.actor = {"simba", 64, 1};
    c.critic = {"simba", 64, 1};
    c.actor_lr = c.critic_lr = c.temperature_lr = 1e-3;
    c.warmup_steps = 2000;
    c.replay_ratio = 1.0;
    p.steps = 20'000;
    p.eval_every = 2'000;
    p.zero_action_return = -1215;
    p.reference_return = -137;
  } else if (name == "mountaincar") {
    c.actor = {"simba", 64, 1};
    c.critic = {"simba", 128, 1};
    // Two critics (clipped double Q) follow from the task: it can terminate.
    c.actor_lr = c.critic_lr = c.temperature_lr = 3e-4;
    c.warmup_steps = 5000;
    // With iid uniform warm-up actions the buffer never holds a goal transition and SAC settles on
    // doing nothing (return 0); held actions reach the goal in most warm-up episodes.
    c.warmup_action_repeat = 20;
    c.replay_ratio = 1.0;
    p.steps = 50'000;
    p.eval_every = 5'000;
    p.eval_episodes = 5;
    p.zero_action_return = 0;
    p.reference_return = 94.7;
  } else if (name == "lqr64" || name == "lqr256") {
    // Measured on lqr64 (benchmarks/results/learning/README.md). The first policies after the
    // warm-up saturate and the undamped integrators run away (rewards of -1e4 to -1e5 per step);
    // a replay buffer of 20k steps forgets those transitions, one of 1e6 keeps the critic's loss
    // at 1e5 for the whole run. Clipped double Q, although the task never terminates, halved the
    // steps to a normalised score of 0.9 (about 90k against 140k with one critic, seed 0); at
    // 100k steps one seed of three was still at 0.899, hence 150k.
    c.actor = {"simba", 64, 1};
    c.critic = {"simba", 128, 1};
    c.num_critics = 2;
    c.actor_lr = c.critic_lr = c.temperature_lr = 3e-4;
    c.warmup_steps = 5000;
    c.replay_ratio = 1.0;
    p.steps = 150'000;
    p.eval_every = 10'000;
    const bool big = name == "lqr256";
    p.zero_action_return = big ? -533.33 : -266.67;
    p.reference_return = big ? -58.6381 : -29.3191;
  } else {  // pendulum16, reacher16
    c.actor = {"simba", 64, 1};
    c.critic = {"simba", 128, 1};
    c.actor_lr = c.critic_lr = c.temperature_lr = 3e-4;
    c.warmup_steps = 5000;
    c.replay_ratio = 1.0;
    p.steps = 100'000;
    p.eval_every = 10'000;
    p.eval_episodes = 5;
    const bool reacher = name == "reacher16";
    p.zero_action_return = reacher ? -179.9 : -1215;
    p.reference_return = reacher ? -5.47 : -137;
  }
  c.batch_size = 256;
  c.buffer_capacity =
      name == "lqr64" || name == "lqr256" ? 20'000 : static_cast<simba::Index>(p.steps);
  if (paper_sizes) {
    c.actor = {"simba", 128, 1};
    c.critic = {"simba", 512, 2};
    c.actor_lr = c.critic_lr = c.temperature_lr = 1e-4;
  }
  // The paper's task-dependent choices: the discount from the episode length, two critics where
  // the task can terminate (lqr64/lqr256 set two above, against the rule).
  c = simba::resolve(c, simba::task_spec(env));
  return p;
}

}  // namespace simba_examples
