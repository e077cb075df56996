// SAC's losses and targets as free functions (include/simba/rl/sac_losses.hpp): values by hand,
// gradients against central differences, the clipped double Q fold, shape errors; and Sac::update
// calls them (its target is soft_td_target of its own inputs).
#include "simba/rl/sac_losses.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <stdexcept>

#include "simba/core/random.hpp"
#include "simba/rl/sac.hpp"
#include "support/tiny_sac.hpp"

namespace simba {
namespace sac_losses_test {
namespace {

using Row = Matrix<double>;

Row row(std::initializer_list<double> v) {
  Row r(1, static_cast<Index>(v.size()));
  Index j = 0;
  for (const double x : v) r(0, j++) = x;
  return r;
}

// Central difference of f at x(0, j).
double numeric(const std::function<double(const Row&)>& f, Row x, Index j, double h = 1e-6) {
  Row a = x, b = x;
  a(0, j) += h;
  b(0, j) -= h;
  return (f(a) - f(b)) / (2 * h);
}

TEST(SacLosses, SoftTdTargetIsTheBellmanBackupStoppedOnlyByTermination) {
  const Row r = row({1.0, -2.0, 0.5}), done = row({0.0, 1.0, 0.0});
  const Row q = row({3.0, 100.0, -1.0}), logp = row({-0.5, 7.0, 2.0});
  Row y;
  soft_td_target<double>(r, done, q, logp, 0.2, 0.9, y);
  EXPECT_DOUBLE_EQ(y(0, 0), 1.0 + 0.9 * (3.0 + 0.2 * 0.5));
  EXPECT_DOUBLE_EQ(y(0, 1), -2.0) << "terminated: the reward alone";
  EXPECT_DOUBLE_EQ(y(0, 2), 0.5 + 0.9 * (-1.0 - 0.2 * 2.0));
  EXPECT_THROW(soft_td_target<double>(r, row({0.0, 1.0}), q, logp, 0.2, 0.9, y),
               std::invalid_argument);
}

TEST(SacLosses, FoldLowerKeepsTheMinimumAndTheFirstCriticOnTies) {
  Row min_q;
  Eigen::Matrix<int, 1, Eigen::Dynamic> argmin;
  fold_lower<double>(row({1.0, 5.0, 2.0}), 0, min_q, argmin);
  fold_lower<double>(row({0.5, 5.0, 3.0}), 1, min_q, argmin);
  fold_lower<double>(row({0.7, 4.0, 2.0}), 2, min_q, argmin);
  EXPECT_EQ(min_q, row({0.5, 4.0, 2.0}));
  EXPECT_EQ(argmin(0, 0), 1);
  EXPECT_EQ(argmin(0, 1), 2);
  EXPECT_EQ(argmin(0, 2), 0) << "a tie keeps the first critic";
  EXPECT_THROW(fold_lower<double>(row({1.0}), 1, min_q, argmin), std::invalid_argument);
}

TEST(SacLosses, ActorLossValueAndGradientsMatchFiniteDifferences) {
  const Row logp = row({-0.3, 1.2, 0.4, -2.0}), q = row({2.0, -1.0, 0.5, 3.0});
  const double alpha = 0.37;
  Row d_logp;
  double d_q = 0;
  const double loss = sac_actor_loss<double>(logp, q, alpha, &d_logp, &d_q);
  EXPECT_NEAR(loss, (alpha * (-0.3 + 1.2 + 0.4 - 2.0) - (2.0 - 1.0 + 0.5 + 3.0)) / 4, 1e-15);
  const auto by_logp = [&](const Row& x) { return sac_actor_loss<double>(x, q, alpha); };
  const auto by_q = [&](const Row& x) { return sac_actor_loss<double>(logp, x, alpha); };
  for (Index j = 0; j < 4; ++j) {
    EXPECT_NEAR(d_logp(0, j), numeric(by_logp, logp, j), 1e-9) << j;
    EXPECT_NEAR(d_q, numeric(by_q, q, j), 1e-9) << j;
  }
  EXPECT_THROW(sac_actor_loss<double>(Row(1, 0), Row(1, 0), alpha), std::invalid_argument);
}

TEST(SacLosses, TemperatureLossDerivativeIsTheLossForLogAlpha) {
  const double log_alpha = std::log(0.25), entropy = -0.7, target = -1.0;
  double d = 0;
  const double loss = sac_temperature_loss(std::exp(log_alpha), entropy, target, &d);
  EXPECT_DOUBLE_EQ(loss, 0.25 * 0.3);
  const double h = 1e-6;
  const double numeric_d = (sac_temperature_loss(std::exp(log_alpha + h), entropy, target) -
                            sac_temperature_loss(std::exp(log_alpha - h), entropy, target)) /
                           (2 * h);
  EXPECT_NEAR(d, numeric_d, 1e-9);
}

TEST(SacLosses, MseCriticLossValueAndGradientMatchFiniteDifferences) {
  const Row q = row({1.0, -0.5, 2.5}), y = row({0.5, 0.5, 2.0});
  Row d_q;
  const double loss = mse_critic_loss<double>(q, y, &d_q);
  EXPECT_DOUBLE_EQ(loss, (0.25 + 1.0 + 0.25) / 3);
  const auto f = [&](const Row& x) { return mse_critic_loss<double>(x, y); };
  for (Index j = 0; j < 3; ++j) EXPECT_NEAR(d_q(0, j), numeric(f, q, j), 1e-8) << j;
  EXPECT_THROW(mse_critic_loss<double>(q, row({1.0})), std::invalid_argument);
}

// Sac::update's target is soft_td_target of the batch's rewards and flags, the target critics'
// lower estimate at the next state and the updated actor's log-probability there.
TEST(SacLosses, SacUpdatesWithTheseFunctions) {
  Sac<double> agent(3, 1, simba_test::tiny_sac_config());
  Rng rng(4);
  const Index b = 16;
  Matrix<double> obs(3, b), action(1, b), reward(1, b), next_obs(3, b), terminated(1, b);
  for (Index j = 0; j < b; ++j) {
    for (Index i = 0; i < 3; ++i) obs(i, j) = uniform(rng, -1.0, 1.0);
    for (Index i = 0; i < 3; ++i) next_obs(i, j) = uniform(rng, -1.0, 1.0);
    action(0, j) = uniform(rng, -1.0, 1.0);
    reward(0, j) = uniform(rng, -2.0, 0.0);
    terminated(0, j) = j % 5 == 0 ? 1.0 : 0.0;
  }
  for (Index j = 0; j < b; ++j) agent.observe(obs.col(j));
  agent.update(obs, action, reward, next_obs, terminated);
  // Recompute the critic loss's target from the agent's state after the actor and temperature
  // steps, with the same noise (critic_loss with accumulate = false changes no parameter).
  Matrix<double> noise(1, b);
  Rng draws(9);
  fill_standard_normal(noise, draws);
  agent.normalize_batch(obs, next_obs);
  (void)agent.critic_loss(agent.normalized_obs(), action, reward, agent.normalized_next_obs(),
                          terminated, noise, false);
  const Matrix<double> y = agent.critic_target();
  const Matrix<double>& logp = agent.actor().log_prob();
  Matrix<double> min_q;
  Eigen::Matrix<int, 1, Eigen::Dynamic> argmin;
  Matrix<double> in(4, b);
  in.topRows(3) = agent.normalized_next_obs();
  in.bottomRows(1) = agent.actor().forward(agent.normalized_next_obs(), noise);
  for (int i = 0; i < agent.num_critics(); ++i)
    fold_lower<double>(agent.target_critic(i).infer(in), i, min_q, argmin);
  Matrix<double> expected;
  soft_td_target<double>(reward, terminated, min_q, agent.actor().log_prob(), agent.alpha(),
                         *agent.config().gamma, expected);
  EXPECT_EQ(logp.cols(), b);
  EXPECT_LE((y - expected).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace sac_losses_test
}  // namespace simba
