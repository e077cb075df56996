// The no-allocation rule: a steady-state training step (forward, backward, AdamW step with an
// unchanged batch size) allocates nothing. Also reports, without asserting, what remains at the
// paper's actor and critic sizes, where Eigen's GEMM packing buffers outgrow the stack.
//
// The same file is built three times (tests/no_allocation.cmake): as is, with a large
// EIGEN_STACK_ALLOCATION_LIMIT and with EIGEN_USE_BLAS. SIMBA_GEMM_ALLOCATION_FREE marks the two
// builds where single-threaded steps must allocate nothing at every size.

// Must precede every other include: it configures Eigen's allocation checks.
#include "support/allocation_counter.hpp"
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/models/value_head.hpp"
#include "simba/optim/adamw.hpp"
#include "simba/rl/sac.hpp"
#include "support/acting_allocations.hpp"

namespace no_allocation_test {
namespace {

using simba::Index;
using simba_test::AllocationCounts;
using simba_test::count_allocations;
using simba_test::describe;
using simba_test::EigenThreads;
using simba_test::steady_state_step_allocations;
using Mat = simba::Matrix<float>;

// A critic: SimbaEncoder + ValueHead trained on a squared error against fixed targets.
class Critic {
 public:
  Critic(Index input_dim, Index hidden, Index blocks, Index batch)
      : encoder_(store_, "critic.encoder", input_dim, hidden, blocks),
        head_(store_, "critic.head", hidden) {
    store_.allocate();
    simba::Rng rng(42);
    encoder_.reset_parameters(rng);
    head_.reset_parameters(rng);
    optimizer_.emplace(store_, simba::AdamWConfig{1e-3});
    x_.resize(input_dim, batch);
    target_.resize(1, batch);
    simba::fill_standard_normal(x_, rng);
    simba::fill_standard_normal(target_, rng);
    dq_.resize(1, batch);
  }

  // One training step; returns the loss before the update.
  float step() {
    store_.zero_grad();
    const Mat& q = head_.forward(encoder_.forward(x_));
    dq_.noalias() = (q - target_) * (2.0f / static_cast<float>(q.cols()));
    const float loss = (q - target_).squaredNorm() / static_cast<float>(q.cols());
    encoder_.backward(head_.backward(dq_));
    optimizer_->step();
    return loss;
  }

  const simba::ParameterStore<float>& store() const { return store_; }

 private:
  simba::ParameterStore<float> store_;
  simba::SimbaEncoder<float> encoder_;
  simba::ValueHead<float> head_;
  std::optional<simba::AdamW<float>> optimizer_;
  Mat x_, target_, dq_;
};

// An actor: SimbaEncoder + TanhGaussianHead with fixed noise and fixed upstream gradients (what
// SAC's actor loss would provide for the action and the log-density).
class Actor {
 public:
  Actor(Index input_dim, Index hidden, Index blocks, Index action_dim, Index batch)
      : encoder_(store_, "actor.encoder", input_dim, hidden, blocks),
        head_(store_, "actor.head", hidden, action_dim) {
    store_.allocate();
    simba::Rng rng(43);
    encoder_.reset_parameters(rng);
    head_.reset_parameters(rng);
    optimizer_.emplace(store_, simba::AdamWConfig{1e-3});
    x_.resize(input_dim, batch);
    noise_.resize(action_dim, batch);
    d_action_.resize(action_dim, batch);
    simba::fill_standard_normal(x_, rng);
    simba::fill_standard_normal(noise_, rng);
    simba::fill_standard_normal(d_action_, rng);
    d_log_prob_ = Mat::Constant(1, batch, 0.1f / static_cast<float>(batch));
  }

  float step() {
    store_.zero_grad();
    const Mat& action = head_.forward(encoder_.forward(x_), noise_);
    const float objective = action.cwiseProduct(d_action_).sum();
    encoder_.backward(head_.backward(d_action_, d_log_prob_));
    optimizer_->step();
    return objective;
  }

  const simba::ParameterStore<float>& store() const { return store_; }

 private:
  simba::ParameterStore<float> store_;
  simba::SimbaEncoder<float> encoder_;
  simba::TanhGaussianHead<float> head_;
  std::optional<simba::AdamW<float>> optimizer_;
  Mat x_, noise_, d_action_, d_log_prob_;
};

void record(const std::string& key, const AllocationCounts& c) {
  std::printf("%s: %s\n", key.c_str(), describe(c).c_str());
  testing::Test::RecordProperty(key + "_operator_new", static_cast<int>(c.operator_new));
  testing::Test::RecordProperty(key + "_eigen_heap", static_cast<int>(c.eigen_heap));
}

TEST(AllocationCounter, SeesOperatorNewAndEigenHeapAllocations) {
  const AllocationCounts by_new = count_allocations([] {
    // A volatile pointer: a new/delete pair whose pointer does not escape may be elided.
    int* volatile p = new int(3);
    delete p;
    std::string s(100, 'x');
    EXPECT_EQ(s.size(), 100u);
  });
  EXPECT_EQ(by_new.operator_new, 2);
  EXPECT_EQ(by_new.eigen_heap, 0);

  const AllocationCounts by_eigen = count_allocations([] {
    Mat m = Mat::Zero(64, 64);
    EXPECT_EQ(m.sum(), 0.0f);
  });
  EXPECT_EQ(by_eigen.operator_new, 0);
  EXPECT_EQ(by_eigen.eigen_heap, 1);

  const AllocationCounts none = count_allocations([] {});
  EXPECT_EQ(none.total(), 0);
}

// The rule itself, at a size where Eigen's packing buffers fit on the stack. One thread: Eigen's
// multi-threaded GEMM allocates its shared packing buffer on every product (see the report).
TEST(NoAllocation, CriticSteadyStateStepAllocatesNothing) {
  EigenThreads threads(1);
  Critic critic(/*input_dim=*/17, /*hidden=*/32, /*blocks=*/2, /*batch=*/64);
  const AllocationCounts c = steady_state_step_allocations(critic);
  EXPECT_EQ(c.total(), 0) << describe(c);
}

TEST(NoAllocation, ActorSteadyStateStepAllocatesNothing) {
  EigenThreads threads(1);
  Actor actor(/*input_dim=*/17, /*hidden=*/32, /*blocks=*/1, /*action_dim=*/6, /*batch=*/64);
  const AllocationCounts c = steady_state_step_allocations(actor);
  EXPECT_EQ(c.total(), 0) << describe(c);
}

// Measurements at the paper's sizes: printed and recorded as test properties. operator new must
// stay at zero everywhere; Eigen heap allocations are GEMM packing buffers larger than
// EIGEN_STACK_ALLOCATION_LIMIT, or the buffer shared by Eigen's threads.
// The one exception, SIMBA_USE_ONEDNN on more than one thread: oneDNN 2.6.3's dnnl_sgemm then
// calls operator new about once per product inside its threading code (12 per step of the small
// critic, 15 of the actor, 17 of the critic: measured, from dnnl_sgemm, no way to turn it off); the
// count is still printed and recorded. Its single-threaded steps are held to zero like the others.
void report(const std::string& name, int threads, AllocationCounts c) {
  record(name + "_threads" + std::to_string(threads), c);
#ifdef SIMBA_USE_ONEDNN
  const bool onednn_threads = threads > 1;
#else
  const bool onednn_threads = false;
#endif
  if (!onednn_threads) {
    EXPECT_EQ(c.operator_new, 0) << name << ": " << describe(c);
  }
#ifdef SIMBA_GEMM_ALLOCATION_FREE
  if (threads == 1) {
    EXPECT_EQ(c.eigen_heap, 0) << name << ": " << describe(c);
  }
#endif
}

TEST(AllocationReport, SmallCriticWithEigenThreads) {
  Critic critic(/*input_dim=*/17, /*hidden=*/32, /*blocks=*/2, /*batch=*/64);
  report("small_critic", Eigen::nbThreads(), steady_state_step_allocations(critic));
}

TEST(AllocationReport, ActorSize) {
  for (int threads : {1, Eigen::nbThreads()}) {
    EigenThreads scope(threads);
    Actor actor(/*input_dim=*/91, /*hidden=*/128, /*blocks=*/1, /*action_dim=*/6, /*batch=*/256);
    report("actor", threads, steady_state_step_allocations(actor));
  }
}

TEST(AllocationReport, CriticSize) {
  for (int threads : {1, Eigen::nbThreads()}) {
    EigenThreads scope(threads);
    Critic critic(/*input_dim=*/91 + 6, /*hidden=*/512, /*blocks=*/2, /*batch=*/256);
    report("critic", threads, steady_state_step_allocations(critic));
  }
}

// A whole SAC update (actor, temperature, critic, target) on a fixed batch, the step Trainer
// repeats. Inputs are drawn once; every update after the first must reuse the agent's buffers.
class SacUpdate {
 public:
  SacUpdate(Index obs_dim, Index action_dim, simba::NetworkConfig actor,
            simba::NetworkConfig critic, int critics, Index batch) {
    simba::SacConfig c;
    c.actor = actor;
    c.critic = critic;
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
  std::optional<simba::Sac<float>> agent_;
  Mat obs_, next_obs_, action_, reward_, terminated_;
};

TEST(NoAllocation, SacUpdateAllocatesNothingAtSmallSizes) {
  EigenThreads threads(1);
  for (int critics : {1, 2}) {
    SacUpdate update(/*obs_dim=*/11, /*action_dim=*/3, {"simba", 32, 1}, {"simba", 32, 2}, critics,
                     /*batch=*/64);
    const AllocationCounts c = steady_state_step_allocations(update);
    EXPECT_EQ(c.total(), 0) << critics << " critics: " << describe(c);
    SacUpdate mlp(11, 3, {"mlp", 32, 2}, {"mlp", 32, 2}, critics, 64);
    const AllocationCounts m = steady_state_step_allocations(mlp);
    EXPECT_EQ(m.total(), 0) << "MLP networks, " << critics << " critics: " << describe(m);
  }
}

// The paper's sizes (actor SimBa h128 1 block, critic SimBa h512 2 blocks, batch 256, the
// 91-dimensional observation and 6-dimensional action of the benchmarks): allocation-free at one
// thread in the BLAS and raised-stack-limit builds, reported in the plain one.
TEST(AllocationReport, SacUpdatePaperSize) {
  EigenThreads scope(1);
  SacUpdate update(91, 6, {"simba", 128, 1}, {"simba", 512, 2}, 1, 256);
  report("sac_update_paper", 1, steady_state_step_allocations(update));
}

// Acting on one observation (Sac::act into the caller's vector, deterministic and stochastic)
// and one critic's Q(s, a) at batch 1 allocate nothing once the agent has acted, also with
// update()s in between (their batch of 16 lives in other buffers). At the benchmarks' small and
// paper sizes (bench_latency.cpp): at batch 1 every product is a matrix-vector product, which
// needs no packing buffer, so the rule holds in every build. One thread, as above.
TEST(NoAllocation, SacActAndCriticInferAllocateNothingAtBatchOne) {
  EigenThreads threads(1);
  struct Size {
    Index obs, act;
    simba::NetworkConfig actor, critic;
  };
  for (const Size& size : {Size{3, 1, {"simba", 64, 1}, {"simba", 64, 1}},
                           Size{85, 6, {"simba", 128, 1}, {"simba", 512, 2}},
                           Size{11, 3, {"mlp", 32, 2}, {"mlp", 32, 2}}}) {
    SCOPED_TRACE(size.actor.arch + " h" + std::to_string(size.critic.hidden));
    simba::SacConfig c;
    c.actor = size.actor;
    c.critic = size.critic;
    c.num_critics = 2;
    c.gamma = 0.99;
    simba::Sac<float> agent(size.obs, size.act, c);
    simba_test::expect_acting_allocation_free(
        agent, size.obs, size.act, [&](const Eigen::VectorXd& o) { agent.observe(o); },
        [&](const Mat& x) -> const Mat& { return agent.critic(0).infer(x); }, "critic infer");
  }
}

}  // namespace
}  // namespace no_allocation_test
