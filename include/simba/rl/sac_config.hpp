// Every hyperparameter of SAC with SimBa in one struct; the defaults are the paper's table
// (docs/conventions.md#sac-with-simba, the authors' sac_simba.yaml). Two of the paper's choices
// depend on the task: the discount (from the episode length) and the number of critics (two where
// the task can terminate). They are std::optional: left unset, the agent built from its environment
// (Sac(env, config), or resolve(config, task_spec(env))) fills them in, and Sac::config() shows the
// values used.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>

#include "simba/core/error.hpp"
#include "simba/rl/networks.hpp"

namespace simba {

namespace detail {
// Shortest round-tripping text of a double, for messages ("1024", "1e+17", "0.3").
inline std::string number_text(double v) {
  char buf[40];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}
}  // namespace detail

struct SacConfig {
  NetworkConfig actor{"simba", 128, 1};
  NetworkConfig critic{"simba", 512, 2};
  // 1 or 2 (clipped double Q). Unset: 2 exactly when the task can terminate, else 1.
  std::optional<int> num_critics;

  double actor_lr = 1e-4;
  double critic_lr = 1e-4;
  double temperature_lr = 1e-4;
  double actor_weight_decay = 1e-2;
  double critic_weight_decay = 1e-2;
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_eps = 1e-8;

  double initial_temperature = 0.01;  // alpha_0
  double target_entropy_scale = 0.5;  // target entropy = -scale * |A|
  double tau = 5e-3;                  // Polyak rate of the target critic
  // Discount in [0, 1]. Unset: discount_heuristic(the task's max_episode_steps).
  std::optional<double> gamma;

  Index batch_size = 256;
  Index buffer_capacity = 1'000'000;
  Index warmup_steps = 5000;  // uniform random actions before any update
  // Each uniform warm-up action is held for this many env steps (a new draw at every multiple of
  // it). 1, the paper's, draws every step. Held actions explore tasks whose reward needs a
  // sustained push: on MountainCar, iid uniform actions never reach the goal in 999 steps, held
  // for 20 steps they do in about 9 episodes of 10.
  Index warmup_action_repeat = 1;
  double replay_ratio = 2.0;  // updates per environment step (fractions accumulate)
  std::uint64_t seed = 0;

  // Upper bounds, checked by validate() before any arithmetic on the values. A step runs at most
  // kMaxReplayRatio + 1 updates; the replay buffer's bytes must also fit in memory (ReplayBuffer
  // checks its byte size before allocating).
  static constexpr double kMaxReplayRatio = 1024;
  static constexpr Index kMaxBatchSize = Index{1} << 20;       // 1,048,576
  static constexpr Index kMaxBufferCapacity = Index{1} << 30;  // 1,073,741,824
};

namespace detail {

// The checks validate(SacConfig) and validate(Td3Config) share, each throwing std::invalid_argument
// with `where` (the struct's name) and the field. Each validate() calls them in its own order, so
// the first field out of range it names is as before.

// The two networks, and num_critics (1 or 2) when set.
inline void validate_networks(const std::string& where, const NetworkConfig& actor,
                              const NetworkConfig& critic, std::optional<int> num_critics) {
  validate(actor, where + ".actor");
  validate(critic, where + ".critic");
  if (num_critics)
    require(*num_critics == 1 || *num_critics == 2, where,
            "num_critics must be 1 or 2, got " + std::to_string(*num_critics));
}

inline void require_finite_nonneg(const std::string& where, double v, const char* name) {
  require(std::isfinite(v) && v >= 0, where, std::string(name) + " must be finite and >= 0");
}

inline void validate_replay_ratio(const std::string& where, double replay_ratio) {
  require(std::isfinite(replay_ratio) && replay_ratio >= 0 &&
              replay_ratio <= SacConfig::kMaxReplayRatio,
          where,
          "replay_ratio must be in [0, " + number_text(SacConfig::kMaxReplayRatio) + "], got " +
              number_text(replay_ratio));
}

// tau in [0, 1]; gamma in [0, 1] when set.
inline void validate_discounting(const std::string& where, double tau,
                                 const std::optional<double>& gamma) {
  require(tau >= 0 && tau <= 1, where, "tau must be in [0, 1]");
  if (gamma) require(*gamma >= 0 && *gamma <= 1, where, "gamma must be in [0, 1]");
}

// The training loop's sizes: batch_size, buffer_capacity (SacConfig's bounds), warmup_steps,
// warmup_action_repeat.
template <class Config>
void validate_loop_sizes(const std::string& where, const Config& c) {
  const auto in_range = [&](Index v, Index max, const char* name) {
    require(v > 0 && v <= max, where,
            std::string(name) + " must be in [1, " + std::to_string(max) + "], got " +
                std::to_string(v));
  };
  in_range(c.batch_size, SacConfig::kMaxBatchSize, "batch_size");
  in_range(c.buffer_capacity, SacConfig::kMaxBufferCapacity, "buffer_capacity");
  require(c.warmup_steps >= 0, where, "warmup_steps must be >= 0");
  require(c.warmup_action_repeat >= 1, where, "warmup_action_repeat must be >= 1");
}

// What the constructors of Td3 and Ppo check (their checked()): validate(c), positive dimensions,
// and gamma set, its one task-dependent field. `agent` names the agent ("Td3"; its configuration
// is `agent`Config), `heuristic` the discount rule the message offers. Returns c.
// The message is built only on failure.
template <class Config>
const Config& checked_agent_config(const Config& c, Index obs_dim, Index act_dim, const char* agent,
                                   const char* heuristic) {
  validate(c);
  require(obs_dim > 0 && act_dim > 0, agent, "observation and action dimensions must be positive");
  if (!c.gamma.has_value())
    require(false, agent,
            std::string(agent) +
                "Config.gamma is unset and no task is given: construct the agent from its "
                "environment, " +
                agent + "(env, config), for " + heuristic + ", or set it");
  return c;
}

}  // namespace detail

// The authors' discount heuristic: T = max_episode_steps / action_repeat,
// gamma = clip((T/5 - 1) / (T/5), 0.95, 0.995).
inline double discount_heuristic(double max_episode_steps, double action_repeat = 1.0) {
  require(max_episode_steps > 0 && action_repeat > 0 && std::isfinite(max_episode_steps) &&
              std::isfinite(action_repeat),
          "discount_heuristic", "episode length and action repeat must be finite and positive");
  const double horizon = max_episode_steps / action_repeat / 5.0;
  return std::clamp((horizon - 1.0) / horizon, 0.95, 0.995);
}

// What the agent needs to know of its task: its sizes and the two facts that choose the paper's
// defaults (see the environment concept in rl/envs/environment.hpp).
struct TaskSpec {
  Index observation_dim = 0;
  Index action_dim = 0;
  int max_episode_steps = 0;
  bool can_terminate = false;
};

// The TaskSpec of any type of the environment concept.
template <typename Env>
TaskSpec task_spec(const Env& env) {
  return {static_cast<Index>(env.observation_dim()), static_cast<Index>(env.action_dim()),
          static_cast<int>(env.max_episode_steps()), static_cast<bool>(env.can_terminate())};
}

// The configuration with its unset task-dependent fields chosen for `task` as the paper does:
// gamma = discount_heuristic(task.max_episode_steps), num_critics = task.can_terminate ? 2 : 1.
// Fields the user set are kept. Throws std::invalid_argument for a non-positive episode length
// when gamma must be derived from it.
inline SacConfig resolve(SacConfig c, const TaskSpec& task) {
  if (!c.num_critics) c.num_critics = task.can_terminate ? 2 : 1;
  if (!c.gamma) {
    require(task.max_episode_steps > 0, "resolve(SacConfig)",
            "the task's max_episode_steps must be positive to derive gamma, got " +
                std::to_string(task.max_episode_steps));
    c.gamma = discount_heuristic(task.max_episode_steps);
  }
  return c;
}

// Throws std::invalid_argument naming the first field out of range. Unset optional fields are
// valid here (resolve() fills them in).
inline void validate(const SacConfig& c) {
  const std::string where = "SacConfig";
  detail::validate_networks(where, c.actor, c.critic, c.num_critics);
  detail::require_finite_nonneg(where, c.actor_lr, "actor_lr");
  detail::require_finite_nonneg(where, c.critic_lr, "critic_lr");
  detail::require_finite_nonneg(where, c.temperature_lr, "temperature_lr");
  detail::require_finite_nonneg(where, c.actor_weight_decay, "actor_weight_decay");
  detail::require_finite_nonneg(where, c.critic_weight_decay, "critic_weight_decay");
  detail::require_finite_nonneg(where, c.target_entropy_scale, "target_entropy_scale");
  detail::validate_replay_ratio(where, c.replay_ratio);
  require(c.initial_temperature > 0 && std::isfinite(c.initial_temperature), where,
          "initial_temperature must be positive");
  detail::validate_discounting(where, c.tau, c.gamma);
  detail::validate_loop_sizes(where, c);
}

}  // namespace simba
