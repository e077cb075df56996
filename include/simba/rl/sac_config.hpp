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
#include <optional>
#include <string>

#include "simba/core/error.hpp"
#include "simba/rl/config_description.hpp"
#include "simba/rl/network_config_description.hpp"
#include "simba/rl/networks.hpp"

namespace simba {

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

// The fields SacConfig, Td3Config and SimbaV2SacConfig describe alike (describe_config below):
// the optimiser's constants, and at the end the training loop's sizes (SacConfig's bounds) and
// the seed.
template <class C, class V>
void describe_adam_fields(C& c, V& visit) {
  constexpr FieldKind kTrain = FieldKind::kTraining;
  visit(FieldInfo{"", "adam_beta1", kTrain, FieldBound::half_open(0, 1), "Adam(W) beta1"},
        c.adam_beta1);
  visit(FieldInfo{"", "adam_beta2", kTrain, FieldBound::half_open(0, 1), "Adam(W) beta2"},
        c.adam_beta2);
  visit(FieldInfo{"", "adam_eps", kTrain, FieldBound::positive(), "Adam(W) epsilon"}, c.adam_eps);
}

template <class C, class V>
void describe_loop_fields(C& c, V& visit) {
  constexpr FieldKind kTrain = FieldKind::kTraining;
  using B = FieldBound;
  visit(FieldInfo{"", "batch_size", kTrain, B::in(1, static_cast<double>(SacConfig::kMaxBatchSize)),
                  "batch size"},
        c.batch_size);
  visit(FieldInfo{"", "buffer_capacity", kTrain,
                  B::in(1, static_cast<double>(SacConfig::kMaxBufferCapacity)),
                  "replay capacity, transitions"},
        c.buffer_capacity);
  visit(FieldInfo{"", "warmup_steps", kTrain, B::at_least(0),
                  "uniform random actions before any update"},
        c.warmup_steps);
  visit(FieldInfo{"", "warmup_action_repeat", kTrain, B::at_least(1),
                  "env steps each warm-up action is held"},
        c.warmup_action_repeat);
  visit(FieldInfo{"", "replay_ratio", kTrain, B::in(0, SacConfig::kMaxReplayRatio),
                  "updates per environment step"},
        c.replay_ratio);
  visit(FieldInfo{"", "seed", kTrain, B::none(), "random engine seed"}, c.seed);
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

namespace detail {
// What every resolve() does with an unset gamma: discount_heuristic(task.max_episode_steps).
// Throws std::invalid_argument (naming `where`) for a non-positive episode length.
inline void resolve_gamma(std::optional<double>& gamma, const TaskSpec& task, const char* where) {
  if (gamma) return;
  require(task.max_episode_steps > 0, where,
          "the task's max_episode_steps must be positive to derive gamma, got " +
              std::to_string(task.max_episode_steps));
  gamma = discount_heuristic(task.max_episode_steps);
}
}  // namespace detail

// The configuration with its unset task-dependent fields chosen for `task` as the paper does:
// gamma = discount_heuristic(task.max_episode_steps), num_critics = task.can_terminate ? 2 : 1.
// Fields the user set are kept. Throws std::invalid_argument for a non-positive episode length
// when gamma must be derived from it.
inline SacConfig resolve(SacConfig c, const TaskSpec& task) {
  if (!c.num_critics) c.num_critics = task.can_terminate ? 2 : 1;
  detail::resolve_gamma(c.gamma, task, "resolve(SacConfig)");
  return c;
}

// The one description of SacConfig (rl/config_description.hpp): every field in declaration order
// with its checkpoint key, kind, bound and help. validate(), sac_config_fields() (the checkpoint's
// list), is_training_field<SacConfig>() and simba_sac's summary.json follow from it.
template <class C, class V, detail::if_config_t<C, SacConfig> = 0>
void describe_config(C& c, V&& visit) {
  constexpr FieldKind kArch = FieldKind::kArchitecture, kTrain = FieldKind::kTraining;
  using B = FieldBound;
  describe_group("actor", c.actor, visit);
  describe_group("critic", c.critic, visit);
  visit(FieldInfo{"", "num_critics", kArch, B::either(1, 2),
                  "1 or 2 (clipped double Q); unset: 2 exactly when the task can terminate"},
        c.num_critics);
  visit(FieldInfo{"", "actor_lr", kTrain, B::finite_nonneg(), "actor learning rate"}, c.actor_lr);
  visit(FieldInfo{"", "critic_lr", kTrain, B::finite_nonneg(), "critic learning rate"},
        c.critic_lr);
  visit(FieldInfo{"", "temperature_lr", kTrain, B::finite_nonneg(), "temperature learning rate"},
        c.temperature_lr);
  visit(FieldInfo{"", "actor_weight_decay", kTrain, B::finite_nonneg(), "actor AdamW decay"},
        c.actor_weight_decay);
  visit(FieldInfo{"", "critic_weight_decay", kTrain, B::finite_nonneg(), "critic AdamW decay"},
        c.critic_weight_decay);
  detail::describe_adam_fields(c, visit);
  visit(FieldInfo{"", "initial_temperature", kTrain, B::positive(), "alpha_0"},
        c.initial_temperature);
  visit(FieldInfo{"", "target_entropy_scale", kTrain, B::finite_nonneg(),
                  "target entropy = -scale * |A|"},
        c.target_entropy_scale);
  visit(FieldInfo{"", "tau", kTrain, B::in(0, 1), "Polyak rate of the target critic"}, c.tau);
  visit(FieldInfo{"", "gamma", kTrain, B::in(0, 1), "discount; unset: the horizon heuristic"},
        c.gamma);
  detail::describe_loop_fields(c, visit);
}

// Throws std::invalid_argument naming the first field out of its bound, in declaration order
// ("SacConfig: tau must be in [0, 1], got 1.5"; "SacConfig.actor: ..." for a network's field),
// then the networks' cross-field rule (validate(NetworkConfig)). Unset optional fields are valid
// here (resolve() fills them in).
inline void validate(const SacConfig& c) {
  validate_fields(c, "SacConfig");
  validate(c.actor, "SacConfig.actor");
  validate(c.critic, "SacConfig.critic");
}

}  // namespace simba
