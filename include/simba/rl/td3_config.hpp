// Every hyperparameter of TD3 (and DDPG, a configuration of the same agent) with SimBa networks in
// one struct. Networks, optimisers, Polyak rate, batch, buffer, warm-up and replay ratio are SAC's
// (docs/conventions.md#sac-with-simba; the paper's DDPG + SimBa uses "the same networks and
// optimisers"); the TD3-specific values are Fujimoto et al.'s: clipped double Q, target policy
// smoothing noise 0.2 clipped at 0.5, policy delay 2, Gaussian exploration noise 0.1.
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

struct Td3Config {
  NetworkConfig actor{"simba", 128, 1};
  NetworkConfig critic{"simba", 512, 2};
  // 2: clipped double Q (the target takes the minimum of the two target critics); 1: DDPG.
  int num_critics = 2;

  double actor_lr = 1e-4;
  double critic_lr = 1e-4;
  double actor_weight_decay = 1e-2;
  double critic_weight_decay = 1e-2;
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_eps = 1e-8;

  double tau = 5e-3;  // Polyak rate of the target actor and target critics
  // Discount in [0, 1]. Unset: discount_heuristic(the task's max_episode_steps), as for SAC.
  std::optional<double> gamma;

  double exploration_noise = 0.1;  // std of the Gaussian added to act()'s action, then clipped
  double target_noise = 0.2;       // std of the target policy smoothing noise (0: none)
  double target_noise_clip = 0.5;  // the smoothing noise is clipped to [-clip, clip]
  // The actor and every target network are updated on every policy_delay-th critic update.
  int policy_delay = 2;

  Index batch_size = 256;
  Index buffer_capacity = 1'000'000;
  Index warmup_steps = 5000;
  // During warm-up the trainer holds each uniform action for this many env steps (as SacConfig's).
  Index warmup_action_repeat = 1;
  double replay_ratio = 2.0;
  std::uint64_t seed = 0;
};

// DDPG with SimBa as the paper runs it: the same networks and optimisers, a deterministic actor,
// Gaussian exploration noise 0.1; one critic, no target policy smoothing, the actor updated on
// every critic update. It keeps a target actor (Lillicrap et al.'s DDPG); the references do not
// say otherwise (docs/conventions.md#ddpg-and-td3).
inline Td3Config ddpg_config() {
  Td3Config c;
  c.num_critics = 1;
  c.target_noise = 0.0;
  c.target_noise_clip = 0.0;
  c.policy_delay = 1;
  return c;
}

// The configuration with gamma chosen for `task` as SAC's is when unset.
inline Td3Config resolve(Td3Config c, const TaskSpec& task) {
  detail::resolve_gamma(c.gamma, task, "resolve(Td3Config)");
  return c;
}

// The one description of Td3Config (rl/config_description.hpp), as SacConfig's: validate(),
// td3_config_fields() and is_training_field<Td3Config>() follow from it. Its batch, buffer and
// replay-ratio bounds are SacConfig's constants.
template <class C, class V, detail::if_config_t<C, Td3Config> = 0>
void describe_config(C& c, V&& visit) {
  constexpr FieldKind kArch = FieldKind::kArchitecture, kTrain = FieldKind::kTraining;
  using B = FieldBound;
  describe_group("actor", c.actor, visit);
  describe_group("critic", c.critic, visit);
  visit(FieldInfo{"", "num_critics", kArch, B::either(1, 2), "2: clipped double Q (TD3); 1: DDPG"},
        c.num_critics);
  visit(FieldInfo{"", "actor_lr", kTrain, B::finite_nonneg(), "actor learning rate"}, c.actor_lr);
  visit(FieldInfo{"", "critic_lr", kTrain, B::finite_nonneg(), "critic learning rate"},
        c.critic_lr);
  visit(FieldInfo{"", "actor_weight_decay", kTrain, B::finite_nonneg(), "actor AdamW decay"},
        c.actor_weight_decay);
  visit(FieldInfo{"", "critic_weight_decay", kTrain, B::finite_nonneg(), "critic AdamW decay"},
        c.critic_weight_decay);
  detail::describe_adam_fields(c, visit);
  visit(FieldInfo{"", "tau", kTrain, B::in(0, 1), "Polyak rate of the target networks"}, c.tau);
  visit(FieldInfo{"", "gamma", kTrain, B::in(0, 1), "discount; unset: the horizon heuristic"},
        c.gamma);
  visit(FieldInfo{"", "exploration_noise", kTrain, B::finite_nonneg(),
                  "std of act()'s Gaussian exploration noise"},
        c.exploration_noise);
  visit(FieldInfo{"", "target_noise", kTrain, B::finite_nonneg(),
                  "std of the target policy smoothing noise (0: none)"},
        c.target_noise);
  visit(FieldInfo{"", "target_noise_clip", kTrain, B::finite_nonneg(),
                  "the smoothing noise is clipped to [-clip, clip]"},
        c.target_noise_clip);
  visit(FieldInfo{"", "policy_delay", kTrain, B::at_least(1),
                  "critic updates per actor and target update"},
        c.policy_delay);
  detail::describe_loop_fields(c, visit);
}

// Throws std::invalid_argument naming the first field out of its bound, in declaration order,
// then the networks' cross-field rule (an unset gamma is valid here).
inline void validate(const Td3Config& c) {
  validate_fields(c, "Td3Config");
  validate(c.actor, "Td3Config.actor");
  validate(c.critic, "Td3Config.critic");
}

}  // namespace simba
