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
  if (!c.gamma) {
    require(task.max_episode_steps > 0, "resolve(SimbaV2SacConfig)",
            "the task's max_episode_steps must be positive to derive gamma, got " +
                std::to_string(task.max_episode_steps));
    c.gamma = discount_heuristic(task.max_episode_steps);
  }
  return c;
}

// Throws std::invalid_argument naming the first field out of range (unset optionals are valid).
inline void validate(const SimbaV2SacConfig& c) {
  const std::string where = "SimbaV2SacConfig";
  const auto net = [&](const SimbaV2NetworkConfig& n, const char* name) {
    require(n.hidden > 0 && n.depth > 0 && n.expansion > 0, where,
            std::string(name) + ": hidden, blocks and expansion must be positive");
  };
  net(c.actor, "actor");
  net(c.critic, "critic");
  require(c.support.atoms >= 2 && std::isfinite(c.support.min) && std::isfinite(c.support.max) &&
              c.support.min < c.support.max,
          where, "support needs at least 2 atoms and finite bounds with min < max");
  if (c.num_critics)
    require(*c.num_critics == 1 || *c.num_critics == 2, where,
            "num_critics must be 1 or 2, got " + std::to_string(*c.num_critics));
  const auto positive = [&](double v, const char* name) {
    require(std::isfinite(v) && v > 0, where, std::string(name) + " must be finite and > 0");
  };
  positive(c.lr_init, "lr_init");
  positive(c.lr_end, "lr_end");
  positive(c.initial_temperature, "initial_temperature");
  positive(c.reward_g_max, "reward_g_max");
  positive(c.adam_eps, "adam_eps");
  require(c.lr_decay_updates > 0, where, "lr_decay_updates must be positive");
  require(c.adam_beta1 >= 0 && c.adam_beta1 < 1 && c.adam_beta2 >= 0 && c.adam_beta2 < 1, where,
          "adam betas must be in [0, 1)");
  require(std::isfinite(c.target_entropy_scale) && c.target_entropy_scale >= 0, where,
          "target_entropy_scale must be finite and >= 0");
  require(c.tau >= 0 && c.tau <= 1, where, "tau must be in [0, 1]");
  if (c.gamma) require(*c.gamma >= 0 && *c.gamma <= 1, where, "gamma must be in [0, 1]");
  require(c.batch_size > 0 && c.buffer_capacity > 0 && c.warmup_steps >= 0 &&
              c.warmup_action_repeat >= 1,
          where,
          "batch_size, buffer_capacity and warmup_action_repeat must be positive, warmup_steps "
          ">= 0");
  require(std::isfinite(c.replay_ratio) && c.replay_ratio >= 0 &&
              c.replay_ratio <= SacConfig::kMaxReplayRatio,
          where, "replay_ratio must be in [0, " + std::to_string(SacConfig::kMaxReplayRatio) + "]");
}

// Every field as (name, exact text) pairs, in declaration order (checkpoints compare them).
inline std::vector<std::pair<std::string, std::string>> simbav2_sac_config_fields(
    const SimbaV2SacConfig& c) {
  std::vector<std::pair<std::string, std::string>> f;
  const auto num = [](double v) { return detail::number_text(v); };
  const auto net = [&](const std::string& name, const SimbaV2NetworkConfig& n) {
    f.emplace_back(name + ".hidden", std::to_string(n.hidden));
    f.emplace_back(name + ".blocks", std::to_string(n.depth));  // checkpoints' name for depth
    f.emplace_back(name + ".expansion", std::to_string(n.expansion));
  };
  net("actor", c.actor);
  net("critic", c.critic);
  f.emplace_back("support.atoms", std::to_string(c.support.atoms));
  f.emplace_back("support.min", num(c.support.min));
  f.emplace_back("support.max", num(c.support.max));
  f.emplace_back("num_critics", c.num_critics ? std::to_string(*c.num_critics) : "unset");
  f.emplace_back("lr_init", num(c.lr_init));
  f.emplace_back("lr_end", num(c.lr_end));
  f.emplace_back("lr_decay_updates", std::to_string(c.lr_decay_updates));
  f.emplace_back("adam_beta1", num(c.adam_beta1));
  f.emplace_back("adam_beta2", num(c.adam_beta2));
  f.emplace_back("adam_eps", num(c.adam_eps));
  f.emplace_back("initial_temperature", num(c.initial_temperature));
  f.emplace_back("target_entropy_scale", num(c.target_entropy_scale));
  f.emplace_back("tau", num(c.tau));
  f.emplace_back("gamma", c.gamma ? num(*c.gamma) : "unset");
  f.emplace_back("reward_g_max", num(c.reward_g_max));
  f.emplace_back("batch_size", std::to_string(c.batch_size));
  f.emplace_back("buffer_capacity", std::to_string(c.buffer_capacity));
  f.emplace_back("warmup_steps", std::to_string(c.warmup_steps));
  f.emplace_back("warmup_action_repeat", std::to_string(c.warmup_action_repeat));
  f.emplace_back("replay_ratio", num(c.replay_ratio));
  f.emplace_back("seed", std::to_string(c.seed));
  return f;
}

}  // namespace simba
