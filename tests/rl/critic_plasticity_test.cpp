// Tests of critic_plasticity (include/simba/rl/critic_plasticity.hpp): it measures the features the
// critic really computes on the probe batch, it changes nothing of training, and it refuses bad
// options.
#include "simba/rl/critic_plasticity.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <stdexcept>

#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/trainer.hpp"
#include "support/tiny_sac.hpp"

namespace simba {
namespace critic_plasticity_test {
namespace {

using envs::Pendulum;

SacConfig tiny_config(int critics = 1) {
  SacConfig c = simba_test::tiny_sac_config(11);
  c.num_critics = critics;
  return c;
}
using simba_test::quiet_loop;

TEST(CriticPlasticity, MeasuresTheCriticsFeaturesOnTheSeededProbeBatch) {
  Sac<float> agent(3, 1, tiny_config(2));
  Trainer<Pendulum> t(agent, Pendulum(50), Pendulum(50), quiet_loop());
  t.train(80);

  CriticPlasticityOptions options;
  options.batch_size = 64;
  options.critic = 1;
  const PlasticityMetrics m = critic_plasticity(agent, t.buffer(), 5, options);

  // The same batch drawn by hand, normalised and fed through the training forward path.
  Rng rng(5);
  ReplayBuffer<float>::Batch batch;
  t.buffer().sample(64, rng, batch);
  Matrix<float> x(4, 64);
  x.topRows(3) = agent.rsnorm().predict(batch.obs);
  x.bottomRows(1) = batch.action;
  agent.critic(1).forward(x);
  const Matrix<float>& f = agent.critic(1).features();
  EXPECT_EQ(f.rows(), 16);
  EXPECT_DOUBLE_EQ(m.dormant_ratio, dormant_ratio(f, 0.1));
  EXPECT_EQ(m.srank, srank(f, 0.01));
  EXPECT_DOUBLE_EQ(m.feature_norm, feature_norm(f));
  EXPECT_GT(m.feature_norm, 0);
  EXPECT_GE(m.srank, 1);
  EXPECT_LE(m.srank, 16);

  // Another seed draws another batch; the same seed the same one.
  EXPECT_NE(critic_plasticity(agent, t.buffer(), 6, options).feature_norm, m.feature_norm);
  EXPECT_EQ(critic_plasticity(agent, t.buffer(), 5, options).feature_norm, m.feature_norm);
}

TEST(CriticPlasticity, ProbingEveryStepLeavesTrainingBitIdentical) {
  const auto run = [](bool probe) {
    auto agent = std::make_unique<Sac<float>>(3, 1, tiny_config());
    Trainer<Pendulum> t(*agent, Pendulum(50), Pendulum(50), quiet_loop());
    for (int i = 0; i < 100; ++i) {
      t.step();
      if (probe) (void)critic_plasticity(*agent, t.buffer(), static_cast<std::uint64_t>(i));
    }
    return parameter_checksum(*agent);
  };
  EXPECT_EQ(run(true), run(false));
}

TEST(CriticPlasticity, RefusesAnEmptyBufferBadOptionsAndOtherDimensions) {
  Sac<float> agent(3, 1, tiny_config());
  ReplayBuffer<float> empty(10, 3, 1);
  EXPECT_THROW(critic_plasticity(agent, empty, 0), std::logic_error);

  ReplayBuffer<float> buffer(10, 3, 1);
  const Eigen::VectorXd obs = Eigen::VectorXd::Ones(3), action = Eigen::VectorXd::Zero(1);
  buffer.add(obs, action, 0.0, obs, false, false);
  EXPECT_NO_THROW(critic_plasticity(agent, buffer, 0));

  CriticPlasticityOptions bad_batch;
  bad_batch.batch_size = 0;
  EXPECT_THROW(critic_plasticity(agent, buffer, 0, bad_batch), std::invalid_argument);
  CriticPlasticityOptions bad_critic;
  bad_critic.critic = 1;
  try {
    critic_plasticity(agent, buffer, 0, bad_critic);
    FAIL() << "critic 1 of a one-critic agent was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("critic_plasticity"), std::string::npos) << e.what();
  }
  ReplayBuffer<float> other(10, 4, 1);
  other.add(Eigen::VectorXd::Ones(4), action, 0.0, Eigen::VectorXd::Ones(4), false, false);
  EXPECT_THROW(critic_plasticity(agent, other, 0), std::invalid_argument);
}

}  // namespace
}  // namespace critic_plasticity_test
}  // namespace simba
