// The no-allocation rule for SimbaV2 (as tests/no_allocation/no_allocation_test.cpp for SimBa): a
// steady-state training step of the SimbaV2 actor and critic (forward, backward, Adam step,
// projection, with an unchanged batch size) allocates nothing. Single-threaded, at sizes where
// Eigen's GEMM packing buffers fit on the stack.

// Must precede every other include: it configures Eigen's allocation checks.
#include "support/allocation_counter.hpp"
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/optim/adamw.hpp"
#include "simba/rl/simbav2_sac.hpp"
#include "simba/v2/simbav2_networks.hpp"
#include "support/acting_allocations.hpp"

namespace v2_no_allocation_test {
namespace {

using simba::Index;
using simba_test::AllocationCounts;
using simba_test::count_allocations;
using simba_test::describe;
using simba_test::EigenThreads;
using simba_test::steady_state_step_allocations;
using Mat = simba::Matrix<float>;

simba::AdamWConfig adam() { return {1e-3, 0.9, 0.999, 1e-8, 0.0}; }

// The critic trained on a cross-entropy against a fixed target distribution, plus a Q term (what
// the actor's loss would send through it).
class Critic {
 public:
  Critic(Index input_dim, Index hidden, Index blocks, Index batch)
      : rng_(42), net_(input_dim, /*act_dim=*/0, {hidden, blocks, 4}, rng_) {
    optimizer_.emplace(net_.params(), adam());
    x_.resize(input_dim, batch);
    simba::fill_standard_normal(x_, rng_);
    d_log_probs_ = Mat::Constant(net_.atoms(), batch, -1.0f / static_cast<float>(net_.atoms()));
    d_q_ = Mat::Constant(1, batch, 0.01f);
  }

  float step() {
    net_.params().zero_grad();
    const Mat& log_p = net_.forward(x_);
    const float loss = log_p.cwiseProduct(d_log_probs_).sum();
    net_.backward(d_log_probs_, d_q_);
    optimizer_->step();
    net_.project();
    return loss;
  }
  const simba::ParameterStore<float>& store() const { return net_.params(); }

 private:
  simba::Rng rng_;
  simba::SimbaV2Critic<float> net_;
  std::optional<simba::AdamW<float>> optimizer_;
  Mat x_, d_log_probs_, d_q_;
};

class Actor {
 public:
  Actor(Index input_dim, Index hidden, Index blocks, Index action_dim, Index batch)
      : rng_(43), net_(input_dim, action_dim, {hidden, blocks, 4}, rng_) {
    optimizer_.emplace(net_.params(), adam());
    x_.resize(input_dim, batch);
    noise_.resize(action_dim, batch);
    d_action_.resize(action_dim, batch);
    simba::fill_standard_normal(x_, rng_);
    simba::fill_standard_normal(noise_, rng_);
    simba::fill_standard_normal(d_action_, rng_);
    d_log_prob_ = Mat::Constant(1, batch, 0.1f / static_cast<float>(batch));
  }

  float step() {
    net_.params().zero_grad();
    const Mat& action = net_.forward(x_, noise_);
    const float objective = action.cwiseProduct(d_action_).sum();
    net_.backward(d_action_, d_log_prob_);
    optimizer_->step();
    net_.project();
    return objective;
  }
  const simba::ParameterStore<float>& store() const { return net_.params(); }

 private:
  simba::Rng rng_;
  simba::SimbaV2Actor<float> net_;
  std::optional<simba::AdamW<float>> optimizer_;
  Mat x_, noise_, d_action_, d_log_prob_;
};

TEST(SimbaV2NoAllocation, CriticSteadyStateStepAllocatesNothing) {
  EigenThreads threads(1);
  Critic critic(/*input_dim=*/17, /*hidden=*/32, /*blocks=*/2, /*batch=*/64);
  const AllocationCounts c = steady_state_step_allocations(critic);
  EXPECT_EQ(c.total(), 0) << describe(c);
}

TEST(SimbaV2NoAllocation, ActorSteadyStateStepAllocatesNothing) {
  EigenThreads threads(1);
  Actor actor(/*input_dim=*/17, /*hidden=*/32, /*blocks=*/1, /*action_dim=*/6, /*batch=*/64);
  const AllocationCounts c = steady_state_step_allocations(actor);
  EXPECT_EQ(c.total(), 0) << describe(c);
}

// A whole SimbaV2Sac update (actor, temperature, critic(s) with the categorical projection, the
// projections onto the sphere, target) on a fixed batch: every update after the first reuses the
// agent's buffers.
class V2SacUpdate {
 public:
  V2SacUpdate(Index obs_dim, Index action_dim, int critics, Index batch) {
    simba::SimbaV2SacConfig c;
    c.actor = {32, 1, 4};
    c.critic = {32, 2, 4};
    c.num_critics = critics;
    c.gamma = 0.99;
    c.batch_size = batch;
    agent_.emplace(obs_dim, action_dim, c);
    simba::Rng rng(5);
    obs_.resize(obs_dim, batch);
    next_obs_.resize(obs_dim, batch);
    action_.resize(action_dim, batch);
    reward_.resize(1, batch);
    simba::fill_standard_normal(obs_, rng);
    simba::fill_standard_normal(next_obs_, rng);
    simba::fill_uniform(action_, rng, -1.0, 1.0);
    simba::fill_standard_normal(reward_, rng);
    terminated_ = Mat::Zero(1, batch);
    terminated_(0, 0) = 1;
  }

  float step() {
    return static_cast<float>(
        agent_->update(obs_, action_, reward_, next_obs_, terminated_).critic_loss);
  }
  const simba::ParameterStore<float>& store() const { return agent_->critic(0).params(); }

 private:
  std::optional<simba::SimbaV2Sac<float>> agent_;
  Mat obs_, next_obs_, action_, reward_, terminated_;
};

// The update's 11 (one critic) / 12 (two critics) allocations were all std::string copies of
// `where` literals longer than the small-string buffer ("SimbaV2Sac::update",
// "project_categorical", "categorical_cross_entropy") in passing shape checks; require_shape now
// has a C-string overload that builds the string only on failure.
TEST(SimbaV2NoAllocation, SacUpdateAllocatesNothingAtSmallSizes) {
  EigenThreads threads(1);
  for (int critics : {1, 2}) {
    V2SacUpdate update(/*obs_dim=*/11, /*action_dim=*/3, critics, /*batch=*/64);
    const AllocationCounts c = steady_state_step_allocations(update);
    EXPECT_EQ(c.total(), 0) << critics << " critics: " << describe(c);
  }
}

// Acting on one observation (SimbaV2Sac::act into the caller's vector, deterministic and
// stochastic) allocates nothing once the agent has acted, also with update()s in between (their
// batch lives in other buffers), and one critic's infer_q at batch 1 neither. At the reference's
// sizes (actor h128 with 1 block, critic h512 with 2) and a small one: at batch 1 every product is
// a matrix-vector product, which needs no packing buffer, so the rule holds in every build.
TEST(SimbaV2NoAllocation, SacActAtBatchOneAllocatesNothing) {
  EigenThreads threads(1);
  struct Size {
    Index obs, act;
    simba::SimbaV2NetworkConfig actor, critic;
  };
  for (const Size& size :
       {Size{3, 1, {32, 1, 4}, {32, 1, 4}}, Size{17, 6, {128, 1, 4}, {512, 2, 4}}}) {
    SCOPED_TRACE("actor h" + std::to_string(size.actor.hidden));
    simba::SimbaV2SacConfig c;
    c.actor = size.actor;
    c.critic = size.critic;
    c.num_critics = 1;  // one critic: the agent's construction is most of the test's time
    c.gamma = 0.99;
    simba::SimbaV2Sac<float> agent(size.obs, size.act, c);
    simba_test::expect_acting_allocation_free(
        agent, size.obs, size.act,
        [&](const Eigen::VectorXd& o) {
          agent.observe(o);
          agent.observe_reward(o(0), 0.0);
        },
        [&](const Mat& x) -> const Mat& { return agent.critic(0).infer_q(x); }, "critic infer_q");
  }
}

}  // namespace
}  // namespace v2_no_allocation_test
