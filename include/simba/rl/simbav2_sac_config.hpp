// Every hyperparameter of SAC with SimbaV2 networks in one struct; the defaults are the reference's
// (docs/conventions.md#simbav2-optimiser-and-schedule; the authors' simbaV2 agent config, whose
// names are given in brackets). As for SacConfig, the discount and the number of critics depend on
// the task and are std::optional: resolve(config, task) fills them in as the reference does.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/config_description.hpp"
#include "simba/rl/sac_config.hpp"
#include "simba/v2/hyper_categorical_value_head.hpp"
#include "simba/v2/simbav2_networks.hpp"

namespace simba {

struct SimbaV2SacConfig {
  // [actor_hidden_dim 128, actor_num_blocks 1], [critic_hidden_dim 512, critic_num_blocks 2].
  SimbaV2NetworkConfig actor = simbav2_actor_defaults();
  SimbaV2NetworkConfig critic = simbav2_critic_defaults();
  // [critic_num_bins 101, critic_min_v -5, critic_max_v 5]
  CategoricalSupport support{101, -5.0, 5.0};
  // [critic_use_cdq] 1 or 2. Unset: 2 exactly when the task can terminate, else 1.
  std::optional<int> num_critics;

  // [actor/critic/temp_learning_rate_init 1e-4, *_learning_rate_end 5e-5]: one linear schedule
  // for the three Adam optimisers, over lr_decay_updates optimiser steps ([num_train_env_steps x
  // updates_per_interaction_step]: the reference counts warm-up steps in the length). Optimiser
  // step k (k = 1, 2, ...) uses learning_rate(k - 1); past the length the rate stays lr_end.
  double lr_init = 1e-4;
  double lr_end = 5e-5;
  std::int64_t lr_decay_updates = 1'000'000;
  // Plain Adam [b1 0.9, b2 0.999, eps 1e-8], no weight decay, no gradient clipping.
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_eps = 1e-8;

  double initial_temperature = 0.01;  // [temp_initial_value]
  double target_entropy_scale = 0.5;  // [temp_target_entropy_coef]: H_target = -scale * |A|
  double tau = 5e-3;                  // [critic_tau]: Polyak rate of the target critic(s)
  // [gamma] in [0, 1]. Unset: discount_heuristic(the task's max_episode_steps).
  std::optional<double> gamma;
  // [normalized_g_max 5]: the reward scaler's G_max bound (scale >= G_max / reward_g_max).
  double reward_g_max = 5.0;

  // For a training loop (the agent does not read them; Trainer does, trainer_agent.hpp):
  // [batch_size 256, buffer_max_length 1M, num_seed_steps 5000, updates_per_interaction_step:
  // the action repeat, 2 on DMC, 1 on MuJoCo] (replay_ratio, in [0, SacConfig::kMaxReplayRatio]);
  // warmup_action_repeat (>= 1) holds each uniform warm-up action for that many steps (1: the
  // reference's independent draws).
  Index batch_size = 256;
  Index buffer_capacity = 1'000'000;
  Index warmup_steps = 5000;
  Index warmup_action_repeat = 1;
  double replay_ratio = 1.0;
  std::uint64_t seed = 0;
};

// optax.linear_schedule(lr_init, lr_end, lr_decay_updates) at `count` (clamped to [0, length]).
inline double learning_rate(const SimbaV2SacConfig& c, std::int64_t count) {
  const std::int64_t n = std::min(std::max<std::int64_t>(count, 0), c.lr_decay_updates);
  const double frac = 1.0 - static_cast<double>(n) / static_cast<double>(c.lr_decay_updates);
  return (c.lr_init - c.lr_end) * frac + c.lr_end;
}

// Unset task-dependent fields chosen for `task` as the reference does (see resolve(SacConfig)).
inline SimbaV2SacConfig resolve(SimbaV2SacConfig c, const TaskSpec& task) {
  if (!c.num_critics) c.num_critics = task.can_terminate ? 2 : 1;
  detail::resolve_gamma(c.gamma, task, "resolve(SimbaV2SacConfig)");
  return c;
}

// The descriptions of SimbaV2NetworkConfig and CategoricalSupport (rl/config_description.hpp):
// all architecture fields.
template <class C, class V, detail::if_config_t<C, SimbaV2NetworkConfig> = 0>
void describe_config(C& n, V&& visit) {
  constexpr FieldKind kArch = FieldKind::kArchitecture;
  visit(FieldInfo{"", "hidden", kArch, FieldBound::at_least(1), "encoder width"}, n.hidden);
  visit(FieldInfo{"", "blocks", kArch, FieldBound::at_least(1),
                  "hyperspherical blocks (the field depth)"},
        n.depth);
  visit(FieldInfo{"", "expansion", kArch, FieldBound::at_least(1), "block MLP expansion factor"},
        n.expansion);
}

// min < max is the cross-field rule validate(SimbaV2SacConfig) adds.
template <class C, class V, detail::if_config_t<C, CategoricalSupport> = 0>
void describe_config(C& s, V&& visit) {
  constexpr FieldKind kArch = FieldKind::kArchitecture;
  visit(FieldInfo{"", "atoms", kArch, FieldBound::at_least(2), "atoms of the value support"},
        s.atoms);
  visit(FieldInfo{"", "min", kArch, FieldBound::finite(), "lowest atom (< max)"}, s.min);
  visit(FieldInfo{"", "max", kArch, FieldBound::finite(), "highest atom (> min)"}, s.max);
}

// The one description of SimbaV2SacConfig: validate(), simbav2_sac_config_fields() and
// is_training_field<SimbaV2SacConfig>() follow from it. The loop's bounds (batch, buffer, replay
// ratio) are SacConfig's.
template <class C, class V, detail::if_config_t<C, SimbaV2SacConfig> = 0>
void describe_config(C& c, V&& visit) {
  constexpr FieldKind kArch = FieldKind::kArchitecture, kTrain = FieldKind::kTraining;
  using B = FieldBound;
  describe_group("actor", c.actor, visit);
  describe_group("critic", c.critic, visit);
  describe_group("support", c.support, visit);
  visit(FieldInfo{"", "num_critics", kArch, B::either(1, 2),
                  "1 or 2; unset: 2 exactly when the task can terminate"},
        c.num_critics);
  visit(FieldInfo{"", "lr_init", kTrain, B::positive(), "learning rate at the first update"},
        c.lr_init);
  visit(FieldInfo{"", "lr_end", kTrain, B::positive(), "learning rate at the schedule's end"},
        c.lr_end);
  visit(FieldInfo{"", "lr_decay_updates", kTrain, B::at_least(1),
                  "length of the linear learning-rate schedule, optimiser steps"},
        c.lr_decay_updates);
  detail::describe_adam_fields(c, visit);
  visit(FieldInfo{"", "initial_temperature", kTrain, B::positive(), "alpha_0"},
        c.initial_temperature);
  visit(FieldInfo{"", "target_entropy_scale", kTrain, B::finite_nonneg(),
                  "target entropy = -scale * |A|"},
        c.target_entropy_scale);
  visit(FieldInfo{"", "tau", kTrain, B::in(0, 1), "Polyak rate of the target critics"}, c.tau);
  visit(FieldInfo{"", "gamma", kTrain, B::in(0, 1), "discount; unset: the horizon heuristic"},
        c.gamma);
  visit(FieldInfo{"", "reward_g_max", kTrain, B::positive(), "the reward scaler's G_max bound"},
        c.reward_g_max);
  detail::describe_loop_fields(c, visit);
}

// Throws std::invalid_argument naming the first field out of its bound, in declaration order,
// then the support's min < max (unset optionals are valid).
inline void validate(const SimbaV2SacConfig& c) {
  validate_fields(c, "SimbaV2SacConfig");
  require(c.support.min < c.support.max, "SimbaV2SacConfig.support",
          "min must be < max, got min " + detail::number_text(c.support.min) + ", max " +
              detail::number_text(c.support.max));
}

// Every field as (name, exact text) pairs, in declaration order (describe_config; reals as the
// shortest round-tripping text, as its checkpoints have always held them).
inline ConfigFields simbav2_sac_config_fields(const SimbaV2SacConfig& c) {
  return config_fields_text(c, detail::number_text);
}

}  // namespace simba
