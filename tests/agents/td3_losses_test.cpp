// TD3's and DDPG's losses and targets as free functions (rl/td3_losses.hpp): the smoothing noise's
// bounds and distribution (seeded), the smoothed target action and the TD target by hand, the
// deterministic actor loss and its gradient against central differences; and Td3 computes its
// target with them.
#include "simba/rl/td3_losses.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "simba/core/random.hpp"
#include "simba/rl/td3.hpp"

namespace simba {
namespace td3_losses_test {
namespace {

using M = Matrix<double>;

M row(std::initializer_list<double> v) {
  M r(1, static_cast<Index>(v.size()));
  Index j = 0;
  for (const double x : v) r(0, j++) = x;
  return r;
}

// sigma 0.2, clip 0.5: every entry in [-0.5, 0.5]; the clipped fraction is P(|N(0, 1)| > 2.5) =
// 0.01242 and the mean 0 (symmetric), within 5 standard errors over 200,000 draws; the unclipped
// entries are exactly 0.2 times the engine's normals.
TEST(Td3Losses, TargetNoiseIsClippedAndHasTheClippedGaussiansStatistics) {
  Rng rng(17), copy = rng;
  Matrix<float> noise(4, 50'000);
  sample_target_noise<float>(0.2, 0.5, rng, noise);
  EXPECT_LE(noise.cwiseAbs().maxCoeff(), 0.5f);
  const double n = static_cast<double>(noise.size());
  const double clipped = static_cast<double>((noise.array().abs() == 0.5f).count()) / n;
  const double p = std::erfc(2.5 / std::sqrt(2.0));
  EXPECT_NEAR(clipped, p, 5 * std::sqrt(p * (1 - p) / n));
  EXPECT_NEAR(noise.cast<double>().mean(), 0.0, 5 * 0.2 / std::sqrt(n));
  Matrix<float> raw(4, 50'000);
  fill_standard_normal(raw, copy);
  for (Index k = 0; k < 100; ++k) {
    if (std::abs(0.2f * raw(k)) < 0.5f) {
      EXPECT_EQ(noise(k), 0.2f * raw(k)) << k;
    }
  }
  EXPECT_TRUE(rng == copy) << "one draw per entry";
}

TEST(Td3Losses, NoTargetNoiseDrawsNothing) {
  Rng rng(3);
  const Rng before = rng;
  M noise = M::Constant(2, 5, 7.0);
  sample_target_noise<double>(0.0, 0.5, rng, noise);
  EXPECT_EQ(noise, M::Zero(2, 5));
  EXPECT_TRUE(rng == before);
  EXPECT_THROW(sample_target_noise<double>(-0.1, 0.5, rng, noise), std::invalid_argument);
  EXPECT_TRUE(rng == before);
}

TEST(Td3Losses, SmoothedTargetActionAddsTheNoiseAndClipsToTheActionRange) {
  M a(2, 3), noise(2, 3), out(2, 3);
  a << 0.5, -0.9, 0.0, 0.95, -0.2, 1.0;
  noise << 0.25, -0.5, 0.5, 0.5, 0.1, -0.5;
  smoothed_target_action<double>(a, noise, out);
  M expected(2, 3);
  expected << 0.75, -1.0, 0.5, 1.0, -0.1, 0.5;
  EXPECT_EQ(out, expected);
  // Into the action rows of a critic's input.
  M in = M::Zero(5, 3);
  smoothed_target_action<double>(a, noise, in.bottomRows(2));
  EXPECT_EQ(in.bottomRows(2), expected);
  EXPECT_EQ(in.topRows(3), M::Zero(3, 3));
  EXPECT_THROW(smoothed_target_action<double>(a, M(2, 2), out), std::invalid_argument);
}

TEST(Td3Losses, TdTargetIsTheBellmanBackupStoppedOnlyByTermination) {
  const M r = row({1.0, -2.0, 0.5}), done = row({0.0, 1.0, 0.0}), q = row({3.0, 100.0, -1.0});
  M y;
  td_target<double>(r, done, q, 0.9, y);
  EXPECT_DOUBLE_EQ(y(0, 0), 1.0 + 0.9 * 3.0);
  EXPECT_DOUBLE_EQ(y(0, 1), -2.0) << "terminated: the reward alone";
  EXPECT_DOUBLE_EQ(y(0, 2), 0.5 - 0.9);
  EXPECT_THROW(td_target<double>(r, row({0.0}), q, 0.9, y), std::invalid_argument);
}

TEST(Td3Losses, DeterministicActorLossAndGradientMatchFiniteDifferences) {
  const M q = row({2.0, -1.0, 0.5, 3.0});
  M d_q;
  EXPECT_DOUBLE_EQ(deterministic_actor_loss<double>(q, &d_q), -(2.0 - 1.0 + 0.5 + 3.0) / 4);
  const double h = 1e-6;
  for (Index j = 0; j < 4; ++j) {
    M a = q, b = q;
    a(0, j) += h;
    b(0, j) -= h;
    const double numeric =
        (deterministic_actor_loss<double>(a) - deterministic_actor_loss<double>(b)) / (2 * h);
    EXPECT_NEAR(d_q(0, j), numeric, 1e-9) << j;
  }
  // A strided row (one row of a critics x B matrix) gives the same loss to rounding.
  M two(2, 4);
  two.row(0) = q;
  two.row(1) = -q;
  EXPECT_NEAR(deterministic_actor_loss<double>(two.topRows(1)), -1.125, 1e-15);
  EXPECT_THROW(deterministic_actor_loss<double>(M(1, 0)), std::invalid_argument);
}

// Td3::critic_loss's target is td_target of the target critics' elementwise minimum at the
// smoothed target action; with the agent's own noise, bit for bit.
TEST(Td3Losses, Td3ComputesItsTargetWithTheseFunctions) {
  Td3Config c;
  c.actor = {"simba", 4, 1};
  c.critic = {"simba", 6, 1};
  c.gamma = 0.9;
  c.seed = 2;
  Td3<double> agent(3, 2, c);
  agent.target_critic(1).params().values().array() += 0.3;
  Rng rng(8);
  const Index b = 6;
  M obs(3, b), next(3, b), action(2, b), reward(1, b), done = M::Zero(1, b);
  for (Index k = 0; k < obs.size(); ++k) obs(k) = uniform(rng, -1.0, 1.0);
  for (Index k = 0; k < next.size(); ++k) next(k) = uniform(rng, -1.0, 1.0);
  for (Index k = 0; k < action.size(); ++k) action(k) = uniform(rng, -1.0, 1.0);
  for (Index k = 0; k < b; ++k) reward(k) = uniform(rng, -1.0, 0.0);
  done(0, 3) = 1;
  M noise;
  Rng engine = agent.rng();
  agent.sample_target_noise(b, noise);
  M expected_noise(2, b);
  sample_target_noise<double>(c.target_noise, c.target_noise_clip, engine, expected_noise);
  EXPECT_EQ(noise, expected_noise);
  (void)agent.critic_loss(obs, action, reward, next, done, noise, false);

  M in(5, b);
  in.topRows(3) = next;
  smoothed_target_action<double>(agent.target_actor().infer(next), noise, in.bottomRows(2));
  const M q0 = agent.target_critic(0).infer(in);
  const M min_q = q0.cwiseMin(agent.target_critic(1).infer(in));
  M y;
  td_target<double>(reward, done, min_q, 0.9, y);
  EXPECT_EQ(agent.critic_target(), y);
}

}  // namespace
}  // namespace td3_losses_test
}  // namespace simba
