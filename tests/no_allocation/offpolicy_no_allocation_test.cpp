// The no-allocation rule for the off-policy pieces: a steady-state forward and backward of the
// DeterministicTanhHead and the GaussianPolicyHead, Td3::update (a critic-only update and a
// policy update), Td3::act, Ppo's collect + update and Ppo::act allocate nothing once a batch size
// has been seen. Small sizes and one Eigen thread, where Eigen's GEMM needs no heap packing buffers
// (see no_allocation_test.cpp). A program of its own: it counts allocations
// (support/allocation_counter.hpp), so it is built header-only (tests/CMakeLists.txt).

// Must precede every other include: it configures Eigen's allocation checks.
#include "support/allocation_counter.hpp"
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/models/deterministic_tanh_head.hpp"
#include "simba/models/gaussian_policy_head.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/ppo.hpp"
#include "simba/rl/td3.hpp"
#include "simba/rl/vector_env.hpp"

namespace offpolicy_no_allocation_test {
namespace {

using simba::Index;
using simba_test::AllocationCounts;
using simba_test::count_allocations;
using simba_test::describe;
using simba_test::EigenThreads;
using Mat = simba::Matrix<float>;

TEST(NoAllocation, PolicyHeadsSteadyStateForwardBackward) {
  EigenThreads threads(1);
  const Index in = 32, act = 4, batch = 64;
  simba::Rng rng(1);
  Mat z(in, batch), d_action(act, batch), action(act, batch), dl(1, batch), dh(1, batch);
  simba::fill_standard_normal(z, rng);
  simba::fill_standard_normal(d_action, rng);
  simba::fill_uniform(action, rng, -0.9, 0.9);
  simba::fill_standard_normal(dl, rng);
  simba::fill_standard_normal(dh, rng);

  simba::ParameterStore<float> det_store;
  simba::DeterministicTanhHead<float> det(det_store, "pi", in, act);
  det_store.allocate();
  det.reset_parameters(rng);
  const auto det_step = [&] {
    det.forward(z);
    det.backward(d_action);
    det.infer(z);
  };
  det_step();
  const AllocationCounts d = count_allocations(det_step);
  EXPECT_EQ(d.total(), 0) << "DeterministicTanhHead: " << describe(d);

  for (const auto squash : {simba::PolicySquash::kTanh, simba::PolicySquash::kNone}) {
    simba::ParameterStore<float> store;
    simba::GaussianPolicyHead<float> head(store, "pi", in, act, squash);
    store.allocate();
    head.reset_parameters(rng);
    const auto step = [&] {
      head.forward(z, action);
      head.backward(dl, dh);
      head.infer_sample(z, d_action);  // any act x batch matrix serves as the noise
      head.infer_deterministic(z);
    };
    step();
    const AllocationCounts g = count_allocations(step);
    EXPECT_EQ(g.total(), 0) << "GaussianPolicyHead: " << describe(g);
  }
}

TEST(NoAllocation, Td3UpdateAndActAllocateNothingAtSmallSizes) {
  EigenThreads threads(1);
  for (const char* arch : {"simba", "mlp"}) {
    SCOPED_TRACE(arch);
    simba::Td3Config c;
    c.actor = {arch, 32, arch == std::string("simba") ? 1 : 2};
    c.critic = {arch, 32, 2};
    c.gamma = 0.99;
    simba::Td3<float> agent(11, 3, c);
    simba::Rng rng(2);
    const Index batch = 64;
    Mat obs(11, batch), next(11, batch), action(3, batch), reward(1, batch);
    simba::fill_standard_normal(obs, rng);
    simba::fill_standard_normal(next, rng);
    simba::fill_uniform(action, rng, -1.0, 1.0);
    simba::fill_standard_normal(reward, rng);
    const Mat terminated = Mat::Zero(1, batch);
    Eigen::VectorXd one_obs = Eigen::VectorXd::Ones(11), one_action(3);
    agent.update(obs, action, reward, next, terminated);  // critic only
    agent.update(obs, action, reward, next, terminated);  // and the policy
    agent.act(one_obs, false, one_action);
    agent.act(one_obs, true, one_action);
    for (int k = 0; k < 2; ++k) {
      const bool policy_step = agent.updates() % 2 == 1;
      const AllocationCounts u =
          count_allocations([&] { agent.update(obs, action, reward, next, terminated); });
      EXPECT_EQ(u.total(), 0) << (policy_step ? "policy update: " : "critic update: ")
                              << describe(u);
    }
    const AllocationCounts a = count_allocations([&] {
      agent.act(one_obs, false, one_action);
      agent.act(one_obs, true, one_action);
    });
    EXPECT_EQ(a.total(), 0) << "act: " << describe(a);
  }
}

// A rollout of 4 Pendulums x 32 steps (no episode ends inside the counted rollouts' bookkeeping
// beyond the reserved capacity), 2 epochs of minibatches of 32, and acting.
TEST(NoAllocation, PpoCollectUpdateAndActAllocateNothingAtSmallSizes) {
  EigenThreads threads(1);
  for (const char* arch : {"simba", "mlp"}) {
    SCOPED_TRACE(arch);
    simba::PpoConfig c;
    c.actor = {arch, 32, 1};
    c.critic = {arch, 32, 1};
    c.gamma = 0.9;
    c.num_envs = 4;
    c.rollout_steps = 32;
    c.minibatch_size = 32;
    c.epochs = 2;
    c.value_clip = 0.2;
    simba::Ppo<float> agent(3, 1, c);
    simba::VectorEnv<simba::envs::Pendulum> venv(std::vector<simba::envs::Pendulum>(4), 7);
    const auto round = [&] {
      agent.collect(venv);
      agent.update();
      venv.clear_finished();
    };
    round();
    for (int k = 0; k < 2; ++k) {
      const AllocationCounts u = count_allocations(round);
      EXPECT_EQ(u.total(), 0) << "Ppo collect + update: " << describe(u);
    }
    Eigen::VectorXd one_obs = Eigen::VectorXd::Ones(3), one_action(1);
    agent.act(one_obs, false, one_action);
    const AllocationCounts a = count_allocations([&] {
      agent.act(one_obs, false, one_action);
      agent.act(one_obs, true, one_action);
    });
    EXPECT_EQ(a.total(), 0) << "Ppo::act: " << describe(a);
  }
}

}  // namespace
}  // namespace offpolicy_no_allocation_test
