// Every hyperparameter of PPO (Schulman et al. 2017) with SimBa or MLP networks in one struct. The
// paper gives no PPO table for SimBa (docs/conventions.md#ppo); the defaults are the usual
// clipped-PPO values for continuous control (SB3's defaults, with RL Zoo's Pendulum rollout shape),
// and the networks are the SimBa actor/critic widths scaled down to PPO's usual small sizes.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include "simba/core/error.hpp"
#include "simba/rl/config_description.hpp"
#include "simba/rl/network_config_description.hpp"
#include "simba/rl/networks.hpp"
#include "simba/rl/sac_config.hpp"

namespace simba {

struct PpoConfig {
  NetworkConfig actor{"simba", 64, 1};
  NetworkConfig critic{"simba", 128, 1};

  double actor_lr = 3e-4;
  double critic_lr = 3e-4;
  double weight_decay = 0.0;  // AdamW decay of both networks (0: Adam)
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_eps = 1e-5;

  // Discount in [0, 1]. Unset: discount_heuristic(the task's max_episode_steps), as for SAC.
  std::optional<double> gamma;
  double gae_lambda = 0.95;

  Index num_envs = 4;          // environments stepped in lockstep
  Index rollout_steps = 1024;  // steps per environment per rollout (T)
  Index epochs = 10;           // passes over the rollout per update
  Index minibatch_size = 64;

  double clip_range = 0.2;  // the ratio is clipped to [1 - clip_range, 1 + clip_range]
  // Value clipping: V_old + clip(V - V_old, -value_clip, value_clip); 0 disables it.
  double value_clip = 0.0;
  double entropy_coef = 0.0;        // the entropy bonus's weight in the policy loss
  bool normalize_advantage = true;  // per minibatch: (A - mean) / (std + 1e-8)
  // Each network's gradient is rescaled to at most this global L2 norm; 0 disables clipping.
  double max_grad_norm = 0.5;
  double init_log_std = 0.0;  // the state-independent log-std parameter's initial value
  // Bound loss on the policy mean: mean_bound_coef * mean_j sum_i max(|mean_ij| - 1, 0)^2 is added
  // to the policy loss, so the means stay near the action range [-1, 1] that the environments'
  // clip enforces (beyond it every sample clips to the bound and the state stops exploring);
  // 0 disables it.
  double mean_bound_coef = 0.0;
  double reward_scale = 1.0;  // rewards are multiplied by this before GAE
  // Linear learning-rate annealing: each update() runs at lr * max(0, 1 - steps / lr_anneal_steps)
  // with `steps` the environment steps collected before its rollout; 0 keeps the rates constant.
  std::int64_t lr_anneal_steps = 0;
  std::uint64_t seed = 0;

  static constexpr Index kMaxRolloutColumns = Index(1) << 24;
};

// The config with an unset gamma filled in from the task.
inline PpoConfig resolve(PpoConfig c, const TaskSpec& task) {
  detail::resolve_gamma(c.gamma, task, "resolve(PpoConfig)");
  return c;
}

// The one description of PpoConfig (rl/config_description.hpp): validate(), ppo_config_fields()
// and is_training_field<PpoConfig>() follow from it. Only the networks are architecture fields.
template <class C, class V, detail::if_config_t<C, PpoConfig> = 0>
void describe_config(C& c, V&& visit) {
  constexpr FieldKind kTrain = FieldKind::kTraining;
  using B = FieldBound;
  describe_group("actor", c.actor, visit);
  describe_group("critic", c.critic, visit);
  visit(FieldInfo{"", "actor_lr", kTrain, B::finite_nonneg(), "actor learning rate"}, c.actor_lr);
  visit(FieldInfo{"", "critic_lr", kTrain, B::finite_nonneg(), "critic learning rate"},
        c.critic_lr);
  visit(FieldInfo{"", "weight_decay", kTrain, B::finite_nonneg(), "AdamW decay (0: Adam)"},
        c.weight_decay);
  detail::describe_adam_fields(c, visit);
  visit(FieldInfo{"", "gamma", kTrain, B::in(0, 1), "discount; unset: the horizon heuristic"},
        c.gamma);
  visit(FieldInfo{"", "gae_lambda", kTrain, B::in(0, 1), "GAE lambda"}, c.gae_lambda);
  visit(FieldInfo{"", "num_envs", kTrain, B::in(1, 4096), "environments stepped in lockstep"},
        c.num_envs);
  visit(FieldInfo{"", "rollout_steps", kTrain,
                  B::in(1, static_cast<double>(PpoConfig::kMaxRolloutColumns)),
                  "steps per environment per rollout"},
        c.rollout_steps);
  visit(FieldInfo{"", "epochs", kTrain, B::in(1, 1000), "passes over the rollout per update"},
        c.epochs);
  visit(FieldInfo{"", "minibatch_size", kTrain, B::at_least(1),
                  "at most num_envs * rollout_steps, and divides it"},
        c.minibatch_size);
  visit(FieldInfo{"", "clip_range", kTrain, B::open(0, 1), "ratio clip"}, c.clip_range);
  visit(FieldInfo{"", "value_clip", kTrain, B::finite_nonneg(), "value clip (0: none)"},
        c.value_clip);
  visit(FieldInfo{"", "entropy_coef", kTrain, B::finite_nonneg(), "entropy bonus weight"},
        c.entropy_coef);
  visit(FieldInfo{"", "normalize_advantage", kTrain, B::none(), "per-minibatch normalisation"},
        c.normalize_advantage);
  visit(FieldInfo{"", "max_grad_norm", kTrain, B::finite_nonneg(),
                  "global gradient norm bound (0: none)"},
        c.max_grad_norm);
  visit(FieldInfo{"", "init_log_std", kTrain, B::in(-5, 2), "initial log-std"}, c.init_log_std);
  visit(FieldInfo{"", "mean_bound_coef", kTrain, B::finite_nonneg(),
                  "weight of the policy mean's bound loss (0: none)"},
        c.mean_bound_coef);
  visit(FieldInfo{"", "reward_scale", kTrain, B::positive(), "reward multiplier before GAE"},
        c.reward_scale);
  visit(FieldInfo{"", "lr_anneal_steps", kTrain, B::at_least(0),
                  "linear learning-rate annealing length, env steps (0: constant)"},
        c.lr_anneal_steps);
  visit(FieldInfo{"", "seed", kTrain, B::none(), "random engine seed"}, c.seed);
}

// Throws std::invalid_argument naming the first field out of its bound, in declaration order, then
// the cross-field rules: the networks', the rollout's size, the minibatch's (an unset gamma is
// valid here).
inline void validate(const PpoConfig& c) {
  const std::string where = "PpoConfig";
  validate_fields(c, where);
  validate(c.actor, where + ".actor");
  validate(c.critic, where + ".critic");
  require(
      c.num_envs * c.rollout_steps <= PpoConfig::kMaxRolloutColumns, where,
      "num_envs * rollout_steps must be at most " + std::to_string(PpoConfig::kMaxRolloutColumns));
  require(c.minibatch_size >= 1 && c.minibatch_size <= c.num_envs * c.rollout_steps, where,
          "minibatch_size must be in [1, num_envs * rollout_steps = " +
              std::to_string(c.num_envs * c.rollout_steps) + "], got " +
              std::to_string(c.minibatch_size));
  require((c.num_envs * c.rollout_steps) % c.minibatch_size == 0, where,
          "minibatch_size (" + std::to_string(c.minibatch_size) +
              ") must divide num_envs * rollout_steps (" +
              std::to_string(c.num_envs * c.rollout_steps) + ")");
}

}  // namespace simba
