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
  if (!c.gamma) {
    require(task.max_episode_steps > 0, "resolve(PpoConfig)",
            "the task's max_episode_steps must be positive to derive gamma, got " +
                std::to_string(task.max_episode_steps));
    c.gamma = discount_heuristic(task.max_episode_steps);
  }
  return c;
}

// Throws std::invalid_argument naming the first field out of range (an unset gamma is valid here).
inline void validate(const PpoConfig& c) {
  const std::string where = "PpoConfig";
  validate(c.actor, where + ".actor");
  validate(c.critic, where + ".critic");
  const auto finite_nonneg = [&](double v, const char* name) {
    require(std::isfinite(v) && v >= 0, where, std::string(name) + " must be finite and >= 0");
  };
  finite_nonneg(c.actor_lr, "actor_lr");
  finite_nonneg(c.critic_lr, "critic_lr");
  finite_nonneg(c.weight_decay, "weight_decay");
  finite_nonneg(c.value_clip, "value_clip");
  finite_nonneg(c.entropy_coef, "entropy_coef");
  finite_nonneg(c.max_grad_norm, "max_grad_norm");
  finite_nonneg(c.mean_bound_coef, "mean_bound_coef");
  require(c.adam_beta1 >= 0 && c.adam_beta1 < 1, where, "adam_beta1 must be in [0, 1)");
  require(c.adam_beta2 >= 0 && c.adam_beta2 < 1, where, "adam_beta2 must be in [0, 1)");
  require(std::isfinite(c.adam_eps) && c.adam_eps > 0, where, "adam_eps must be finite and > 0");
  if (c.gamma) require(*c.gamma >= 0 && *c.gamma <= 1, where, "gamma must be in [0, 1]");
  require(c.gae_lambda >= 0 && c.gae_lambda <= 1, where, "gae_lambda must be in [0, 1]");
  require(std::isfinite(c.clip_range) && c.clip_range > 0 && c.clip_range < 1, where,
          "clip_range must be in (0, 1), got " + detail::number_text(c.clip_range));
  require(std::isfinite(c.init_log_std) && c.init_log_std >= -5 && c.init_log_std <= 2, where,
          "init_log_std must be in [-5, 2]");
  require(std::isfinite(c.reward_scale) && c.reward_scale > 0, where,
          "reward_scale must be finite and > 0");
  require(c.lr_anneal_steps >= 0, where, "lr_anneal_steps must be >= 0");
  require(c.num_envs >= 1 && c.num_envs <= 4096, where,
          "num_envs must be in [1, 4096], got " + std::to_string(c.num_envs));
  require(
      c.rollout_steps >= 1 && c.rollout_steps <= PpoConfig::kMaxRolloutColumns, where,
      "rollout_steps must be >= 1 and at most " + std::to_string(PpoConfig::kMaxRolloutColumns));
  require(
      c.num_envs * c.rollout_steps <= PpoConfig::kMaxRolloutColumns, where,
      "num_envs * rollout_steps must be at most " + std::to_string(PpoConfig::kMaxRolloutColumns));
  require(c.epochs >= 1 && c.epochs <= 1000, where,
          "epochs must be in [1, 1000], got " + std::to_string(c.epochs));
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
