// The batch-1 acting check shared by the allocation programs of SAC and SimbaV2 SAC: in steady
// state, act (deterministic and stochastic, into the caller's vector) and one critic's Q at
// batch 1 allocate nothing, over two rounds each followed by an update on a batch of 16 (so the
// update's buffers are live and the acting buffers must be their own).
#pragma once

// First: it configures Eigen, so it must precede every Eigen header.
#include "support/allocation_counter.hpp"
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>

#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba_test {

// `agent` has act(obs, deterministic, action) and update(obs, action, reward, next, terminated);
// `observe(obs)` feeds it one observation (its RSNorm, and SimbaV2's reward scaler);
// `critic_q(obs_action)` returns one critic's 1 x 1 Q at batch 1; `critic_name` names that call in
// failure messages.
template <typename Agent, typename Observe, typename CriticQ>
void expect_acting_allocation_free(Agent& agent, simba::Index obs_dim, simba::Index act_dim,
                                   Observe observe, CriticQ critic_q, const char* critic_name) {
  using Mat = simba::Matrix<float>;
  simba::Rng rng(8);
  Eigen::VectorXd obs(obs_dim), action(act_dim);
  for (int i = 0; i < 10; ++i) {
    simba::fill_standard_normal(obs, rng);
    observe(obs);
  }
  const simba::Index batch = 16;
  Mat b_obs(obs_dim, batch), b_next(obs_dim, batch), b_action(act_dim, batch), b_reward(1, batch);
  simba::fill_standard_normal(b_obs, rng);
  simba::fill_standard_normal(b_next, rng);
  simba::fill_uniform(b_action, rng, -1.0, 1.0);
  simba::fill_standard_normal(b_reward, rng);
  const Mat b_terminated = Mat::Zero(1, batch);
  Mat obs_action(obs_dim + act_dim, 1);
  simba::fill_standard_normal(obs_action, rng);

  for (bool deterministic : {true, false}) agent.act(obs, deterministic, action);
  critic_q(obs_action);
  for (int round = 0; round < 2; ++round) {
    for (bool deterministic : {true, false}) {
      const Eigen::VectorXd before = action;
      const AllocationCounts counts =
          count_allocations([&] { agent.act(obs, deterministic, action); });
      EXPECT_EQ(counts.total(), 0) << (deterministic ? "deterministic" : "stochastic")
                                   << " act, round " << round << ": " << describe(counts);
      EXPECT_TRUE(action.allFinite());
      if (!deterministic) {
        EXPECT_TRUE((action.array() != before.array()).any()) << "the sample is tanh(mean)";
      }
    }
    float q = 0;
    const AllocationCounts counts = count_allocations([&] { q = critic_q(obs_action)(0, 0); });
    EXPECT_EQ(counts.total(), 0) << critic_name << ", round " << round << ": " << describe(counts);
    EXPECT_TRUE(std::isfinite(q));
    agent.update(b_obs, b_action, b_reward, b_next, b_terminated);
  }
}

}  // namespace simba_test
