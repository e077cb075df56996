// The agent concept of the training loop (trainer.hpp): what Trainer<Env, Agent> calls on an agent,
// the checkpoint hooks it needs (TrainerAgentTraits), and a compile-time check
// (is_trainer_agent_v). Sac and Td3 (td3_checkpoint.hpp) meet it.
//
// An agent type A, with `a` an A& and `ca` a const A&, meets the concept when:
//   - ca.config() returns a struct with the loop's settings: warmup_steps, warmup_action_repeat
//     (>= 1), replay_ratio (in [0, SacConfig::kMaxReplayRatio]), batch_size, buffer_capacity,
//     seed (std::uint64_t; the loop's engines derive from it);
//   - ca.observation_dim(), ca.action_dim() (Index);
//   - a.observe(obs) adds one raw observation (Eigen::VectorXd) to the agent's input statistics,
//     once per env step, before acting;
//   - a.act(obs, deterministic) returns an Eigen::VectorXd action in [-1, 1]^A (deterministic:
//     for evaluation);
//   - a.update(batch), batch a ReplayBuffer<Scalar>::Batch, returns statistics with critic_loss
//     and actor_loss (double); optional members alpha, entropy, q_mean are averaged too when
//     present, and an optional bool actor_updated makes the actor loss a mean over the updates
//     where it is true (TD3's delayed policy updates);
//   - ca.updates() (std::int64_t) counts updates;
//   - a.rsnorm() (a RunningNorm<T>&, any T: Sac's and Td3's are RunningNorm<Scalar>, SimbaV2Sac's
//     RunningNorm<double>) and a.rng() (Rng&): the state observe() and act() change, which a
//     refused env step restores;
//   - optionally a.observe_reward(reward, done) (double, double; has_observe_reward_v): the loop
//     then gives it every committed transition's reward and done = terminated || truncated, once,
//     at the end of that env step (after its updates, before evaluation and checkpoint), warm-up
//     included. So the updates of env step t see the rewards through step t - 1, as with a call
//     before acting at step t (SimbaV2Sac's protocol: its reward scaler); agents without it (Sac,
//     Td3) are untouched;
//     With ca.check_reward(reward, done) as well (has_check_reward_v), the loop calls it before
//     the step commits, so a reward observe_reward would refuse leaves the trainer unchanged;
//   - optionally ca.alpha(): reported as the temperature of a window without updates (else NaN);
//   - TrainerAgentTraits<A> is specialised: Scalar, the checkpoint section prefix, and the staged
//     checkpoint hooks write(w, ca), read(reader, ca) (validates against the agent, changes
//     nothing, throws CheckpointError) and apply(a, state) (assigns, cannot fail), so that a
//     refused trainer checkpoint changes nothing.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <type_traits>
#include <utility>

#include "simba/core/checkpoint.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/sac.hpp"

namespace simba {

// The checkpoint hooks of an agent type; specialised for each agent (undefined otherwise).
template <typename Agent>
struct TrainerAgentTraits;

// Each agent's are its checkpoint hooks (AgentCheckpointTraits, staged_agent_checkpoint.hpp) and
// kName, the algorithm's name in messages.
template <typename S>
struct TrainerAgentTraits<Sac<S>> : AgentCheckpointTraits<Sac<S>> {
  static constexpr const char* kName = "sac";
};

namespace detail {

template <typename T>
struct is_running_norm_ref : std::false_type {};
template <typename T>
struct is_running_norm_ref<RunningNorm<T>&> : std::true_type {};

template <typename T, typename = void>
struct has_alpha_getter : std::false_type {};
template <typename T>
struct has_alpha_getter<T, std::void_t<decltype(std::declval<const T&>().alpha())>>
    : std::true_type {};

template <typename A, typename = void>
struct has_observe_reward : std::false_type {};
template <typename A>
struct has_observe_reward<A, std::void_t<decltype(std::declval<A&>().observe_reward(0.0, 0.0))>>
    : std::true_type {};

template <typename A, typename = void>
struct has_check_reward : std::false_type {};
template <typename A>
struct has_check_reward<A, std::void_t<decltype(std::declval<const A&>().check_reward(0.0, 0.0))>>
    : std::true_type {};

template <typename T, typename = void>
struct has_trainer_traits : std::false_type {};
template <typename T>
struct has_trainer_traits<T, std::void_t<typename TrainerAgentTraits<T>::Scalar>> : std::true_type {
};

template <typename A, typename = void>
struct trainer_agent_calls : std::false_type {};
template <typename A>
struct trainer_agent_calls<
    A, std::void_t<decltype(std::declval<const A&>().config().warmup_steps),
                   decltype(std::declval<const A&>().config().warmup_action_repeat),
                   decltype(std::declval<const A&>().config().replay_ratio),
                   decltype(std::declval<const A&>().config().batch_size),
                   decltype(std::declval<const A&>().config().buffer_capacity),
                   decltype(std::declval<const A&>().config().seed),
                   decltype(std::declval<const A&>().observation_dim()),
                   decltype(std::declval<const A&>().action_dim()),
                   decltype(std::declval<A&>().observe(std::declval<const Eigen::VectorXd&>())),
                   decltype(std::declval<Eigen::VectorXd&>() = std::declval<A&>().act(
                                std::declval<const Eigen::VectorXd&>(), true)),
                   decltype(std::declval<double&>() =
                                std::declval<A&>()
                                    .update(std::declval<const typename ReplayBuffer<
                                                typename TrainerAgentTraits<A>::Scalar>::Batch&>())
                                    .critic_loss),
                   decltype(std::declval<double&>() =
                                std::declval<A&>()
                                    .update(std::declval<const typename ReplayBuffer<
                                                typename TrainerAgentTraits<A>::Scalar>::Batch&>())
                                    .actor_loss),
                   decltype(std::declval<std::int64_t&>() = std::declval<const A&>().updates()),
                   decltype(std::declval<A&>().rsnorm()),
                   decltype(std::declval<Rng&>() = std::declval<A&>().rng())>>
    : is_running_norm_ref<decltype(std::declval<A&>().rsnorm())> {};

template <typename A>
constexpr bool trainer_agent_check() {
  if constexpr (has_trainer_traits<A>::value)
    return trainer_agent_calls<A>::value;
  else
    return false;
}

}  // namespace detail

// Whether A meets the agent concept above (for a static_assert with a readable message).
template <typename A>
inline constexpr bool is_trainer_agent_v = detail::trainer_agent_check<A>();

// Whether the loop feeds A's observe_reward(reward, done) (see the concept above).
template <typename A>
inline constexpr bool has_observe_reward_v = detail::has_observe_reward<A>::value;

// Whether A has check_reward(reward, done) const: throws what observe_reward would, changing
// nothing (SimbaV2Sac), so that the loop refuses such a reward before the step commits.
template <typename A>
inline constexpr bool has_check_reward_v = detail::has_check_reward<A>::value;

}  // namespace simba
