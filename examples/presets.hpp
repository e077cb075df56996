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
#include "simba/rl/ppo_config.hpp"
#include "simba/rl/sac_config.hpp"
#include "tasks.hpp"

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
  const simba::AnyEnv env = make_task_env(name);  // std::invalid_argument for an unknown name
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
  } else if (is_dmc_name(name)) {
    // The SimBa authors' DMC settings (ENVIRONMENTS_MUJOCO.md section 8): the environment repeats
    // each action twice (dmc::DmcEnv's default), so an episode is 500 agent steps of 1000
    // dm_control steps and gamma resolves to 0.99; 5,000 uniform warm-up transitions; 2 updates per
    // agent step; 10 deterministic evaluation episodes every 50k dm_control steps (25k agent
    // steps); the paper's networks and learning rate always (paper_sizes does not change them).
    // Steps here are the trainer's, agent steps: the preset's 50,000 are 100k environment steps.
    c.actor = {"simba", 128, 1};
    c.critic = {"simba", 512, 2};
    c.actor_lr = c.critic_lr = c.temperature_lr = 1e-4;
    c.warmup_steps = 5000;
    c.replay_ratio = 2.0;
    p.steps = 50'000;
    p.eval_every = 25'000;
    p.eval_episodes = 10;
    // SimBa's published mean at 100k environment steps (10 seeds).
    if (name == "dmc:cartpole-swingup") p.reference_return = 869;
    if (name == "dmc:pendulum-swingup") p.reference_return = 575;
    if (name == "dmc:cheetah-run") p.reference_return = 559;
    if (name == "dmc:walker-walk") p.reference_return = 951;
    if (name == "dmc:reacher-easy") p.reference_return = 854;
    if (name == "dmc:reacher-hard") p.reference_return = 939;
    if (name == "dmc:hopper-stand") p.reference_return = 172;
    if (name == "dmc:hopper-hop") p.reference_return = 86;
    if (name == "dmc:finger-spin") p.reference_return = 659;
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

// PPO's recipe for a task (simba_sac --algo ppo): the agent's configuration (gamma resolved) and
// the loop's length; evaluation and reference returns are env_preset's. Rollouts of 4 x 1024 steps,
// 10 epochs of minibatches of 64 and lr 1e-3 follow RL Zoo's Pendulum PPO (gamma 0.9, lambda
// 0.95, clip 0.2, no entropy bonus) with a state-independent log-std instead of its gSDE; the
// initial log-std of -0.5 (std 0.61) measured better than 0 on Pendulum (seed 0: -191 against
// -225 at 100k steps). The other tasks keep the same shape with the horizon discount heuristic and
// lr 3e-4: untuned starting points. Measured at 100k steps (final eval, seeds 0/1/2): Pendulum
// SimBa -197.1/-225.5/-101.3; Pendulum MLP of the same parameter counts (actor 3 x 128, critic
// 3 x 256: 33,666 and 132,865) -801.0/-223.1/-509.7 (seed 0 reached -198 at 33k, then fell);
// MountainCar (initial log-std 0.5, below) SimBa 93.4/93.2/95.0, 7 of seeds 0-9 solved.
struct PpoPreset {
  simba::PpoConfig ppo;
  std::int64_t steps = 0;
};

inline PpoPreset ppo_preset(const std::string& name) {
  const simba::AnyEnv env = make_task_env(name);  // std::invalid_argument for an unknown name
  PpoPreset p;
  simba::PpoConfig& c = p.ppo;
  c.actor = {"simba", 64, 1};
  c.critic = {"simba", 128, 1};
  c.num_envs = 4;
  c.rollout_steps = 1024;
  c.epochs = 10;
  c.minibatch_size = 64;
  c.clip_range = 0.2;
  c.entropy_coef = 0.0;
  c.max_grad_norm = 0.5;
  c.gae_lambda = 0.95;
  if (name == "pendulum") {
    c.gamma = 0.9;
    c.actor_lr = c.critic_lr = 1e-3;
    c.init_log_std = -0.5;
    // The bound loss on the policy mean (ppo_config.hpp): without it 4 of seeds 0-29 end below
    // -250 (13 and 18 in a spinning limit cycle, -590 and -720), the failing runs with 0.3-0.6 of
    // the rollout's action means beyond the clip at +-1 from mid-run on (against 0.05-0.15 in the
    // runs that learn to balance). With coefficient 1: 1 of 30 below -250 (seed 4, -465: two
    // episodes stuck near the bottom), mean -173.9 against -211.0
    // (benchmarks/results/learning/ppo_pendulum/).
    c.mean_bound_coef = 1.0;
    // An entropy bonus of 0.01 keeps the log-std from collapsing (-1.7 at the end without it).
    // With the bound loss alone seed 4's mean pushes full torque from starts 0.2-0.7 rad off the
    // bottom, where gravity wins and the pendulum stays (22 of 360 grid starts, -1500): at gamma
    // 0.9 (a 10-step horizon) that fixed point and a swing-up differ by 0.5-3 % of the discounted
    // return, so only exploration gets out. Gamma 0.95 or 0.98 remove it but 2-3 of seeds 0-9
    // then spin. With the bonus: seeds 0-9 mean -176.5 (worst -238.7), unseen seeds 30-39 -169.4
    // (worst -222.1); seed 0 still has 39 of 360 trapped grid starts
    // (benchmarks/results/learning/ppo_pendulum/).
    c.entropy_coef = 0.01;
    p.steps = 100'000;
  } else if (name == "mountaincar") {
    // Sparse goal reward: keep exploration up and add a small entropy bonus. An initial log-std of
    // 0.5 (std 1.65: most actions saturate at +-1, which builds momentum) against 0 (std 1) took
    // the seeds that reach the goal from 3 of 10 to 7 of 10 with SimBa (MLP of the same size: 2 to
    // 5 of 10); rollouts of 256 steps did as well (7 of 10); entropy 0.05 or 0.1, gamma 0.9999,
    // lambda 0.98 or lr 1e-4 did not help (benchmarks/results/learning/README.md).
    c.actor_lr = c.critic_lr = 3e-4;
    c.entropy_coef = 0.01;
    c.init_log_std = 0.5;
    p.steps = 100'000;
  } else {  // lqr64, lqr256, pendulum16, reacher16
    c.actor_lr = c.critic_lr = 3e-4;
    c.init_log_std = -0.5;
    p.steps = 200'000;
  }
  // Learning rates annealed linearly to 0 over the run (simba_sac sets lr_anneal_steps to the
  // run's --steps): with constant rates the Pendulum policy's std keeps shrinking and late updates
  // overshoot (seed 0: eval -100 at 82k steps, -377 at 102k, approx KL 0.27 in the last update).
  c.lr_anneal_steps = p.steps;
  c = simba::resolve(c, simba::task_spec(env));
  return p;
}

}  // namespace simba_examples
