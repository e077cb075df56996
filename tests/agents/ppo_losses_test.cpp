// PPO's losses as free functions (rl/ppo_losses.hpp): the clipped surrogate by hand for a ratio
// inside and outside the clip range on each side and both signs of the advantage, the value loss
// with and without clipping, the bound loss, the advantage normalisation, and the gradients
// against central differences in double (away from the kinks); Ppo's minibatch loss is built from
// them (the same losses bit for bit).
#include "simba/rl/ppo_losses.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <stdexcept>

#include "simba/core/random.hpp"
#include "simba/rl/ppo.hpp"

namespace simba {
namespace ppo_losses_test {
namespace {

using M = Matrix<double>;

M row(std::initializer_list<double> v) {
  M r(1, static_cast<Index>(v.size()));
  Index j = 0;
  for (const double x : v) r(0, j++) = x;
  return r;
}

// Central difference of f at x(k).
double numeric(const std::function<double(const M&)>& f, const M& x, Index k, double h = 1e-6) {
  M a = x, b = x;
  a(k) += h;
  b(k) -= h;
  return (f(a) - f(b)) / (2 * h);
}

// Six samples, e = 0.2: ratios 1.1 (inside), 1.5 (above), 0.5 (below), each with A > 0 and A < 0.
// min(r A, clip(r) A): inside both terms agree; above with A > 0 and below with A < 0 the clipped
// term is the minimum (no gradient); above with A < 0 and below with A > 0 the unclipped one is.
TEST(PpoLosses, ClippedSurrogateByHandOnEachSideOfTheClipRange) {
  const double r[6] = {1.1, 1.5, 0.5, 1.1, 1.5, 0.5};
  const double a[6] = {2.0, 2.0, 2.0, -1.0, -1.0, -1.0};
  const double min_term[6] = {1.1 * 2, 1.2 * 2, 0.5 * 2, -1.1, -1.5, -0.8};
  const bool unclipped[6] = {true, false, true, true, true, false};
  M logp(1, 6), old = M::Zero(1, 6), adv(1, 6);
  for (Index j = 0; j < 6; ++j) {
    logp(0, j) = std::log(r[j]);
    adv(0, j) = a[j];
  }
  M d;
  const PpoSurrogate s = ppo_clipped_surrogate<double>(logp, old, adv, 0.2, &d);
  double expected = 0, kl = 0;
  for (Index j = 0; j < 6; ++j) {
    expected -= min_term[j] / 6;
    kl += ((r[j] - 1) - std::log(r[j])) / 6;
    EXPECT_NEAR(d(0, j), unclipped[j] ? -a[j] * r[j] / 6 : 0.0, 1e-15) << j;
  }
  EXPECT_NEAR(s.loss, expected, 1e-14);
  EXPECT_DOUBLE_EQ(s.clip_fraction, 4.0 / 6);
  EXPECT_NEAR(s.approx_kl, kl, 1e-15);
  // Away from the clip bounds the gradient is the central difference, in every case.
  const auto f = [&](const M& x) { return ppo_clipped_surrogate<double>(x, old, adv, 0.2).loss; };
  for (Index j = 0; j < 6; ++j) EXPECT_NEAR(d(0, j), numeric(f, logp, j), 1e-8) << j;
  EXPECT_THROW(ppo_clipped_surrogate<double>(logp, row({0.0}), adv, 0.2), std::invalid_argument);
}

TEST(PpoLosses, ValueLossWithAndWithoutClippingAndItsGradient) {
  const M v = row({1.0, 0.0, 2.0, -1.0}), ret = row({0.5, 1.0, 0.0, -1.5});
  const M old = row({1.2, 0.6, 1.0, 0.0});
  M d;
  EXPECT_DOUBLE_EQ(ppo_value_loss<double>(v, ret, old, 0.0, &d),
                   0.5 * (0.25 + 1.0 + 4.0 + 0.25) / 4);
  for (Index j = 0; j < 4; ++j) EXPECT_DOUBLE_EQ(d(0, j), (v(0, j) - ret(0, j)) / 4) << j;
  // c = 0.3: V - V_old = -0.2 (inside: both errors the same), -0.6 (clipped: V_old - 0.3 = 0.3,
  // error -0.7 smaller than -1.0: the unclipped is kept), 1.0 (clipped to 1.3, error 1.3 smaller
  // than 2.0), -1.0 (clipped to -0.3, error 1.2 larger than 0.5: the clipped one, no gradient).
  const double loss = ppo_value_loss<double>(v, ret, old, 0.3, &d);
  EXPECT_NEAR(loss, 0.5 * (0.25 + 1.0 + 4.0 + 1.44) / 4, 1e-15);
  EXPECT_DOUBLE_EQ(d(0, 3), 0.0) << "the clipped term holds: V gets no gradient";
  const auto f = [&](const M& x) { return ppo_value_loss<double>(x, ret, old, 0.3); };
  for (Index j = 0; j < 4; ++j) EXPECT_NEAR(d(0, j), numeric(f, v, j), 1e-8) << j;
}

TEST(PpoLosses, MeanBoundLossPenalisesOnlyMeansBeyondOneAndAddsItsGradient) {
  M mean(2, 3);
  mean << 0.5, 1.5, -2.0, -0.9, 1.0, -1.25;
  M d = M::Constant(2, 3, 1.0);
  const double loss = mean_bound_loss<double>(mean, 0.4, &d);
  EXPECT_NEAR(loss, 0.4 * (0.25 + 1.0 + 0.0625) / 3, 1e-15);
  const auto f = [&](const M& x) { return mean_bound_loss<double>(x, 0.4); };
  for (Index k = 0; k < 6; ++k) {
    if (k == 3) continue;  // |mean| = 1: the kink
    EXPECT_NEAR(d(k) - 1.0, numeric(f, mean, k), 1e-8) << k;
  }
  EXPECT_EQ(d(0), 1.0) << "inside the range: nothing added";
  M untouched = M::Constant(2, 3, 1.0);
  EXPECT_EQ(mean_bound_loss<double>(mean, 0.0, &untouched), 0.0);
  EXPECT_EQ(untouched, M::Constant(2, 3, 1.0));
  // A strided mean (a block) gives the same loss.
  M wide = M::Zero(3, 3);
  wide.topRows(2) = mean;
  EXPECT_NEAR(mean_bound_loss<double>(wide.topRows(2), 0.4), loss, 1e-15);
}

TEST(PpoLosses, AdvantageNormalisationUsesTheUnbiasedStd) {
  const M a = row({1.0, 2.0, 3.0, 6.0});
  M n;
  normalize_advantages<double>(a, n);
  const double mu = 3.0, sd = std::sqrt((4.0 + 1.0 + 0.0 + 9.0) / 3);
  for (Index j = 0; j < 4; ++j) EXPECT_NEAR(n(0, j), (a(0, j) - mu) / (sd + 1e-8), 1e-15) << j;
  normalize_advantages<double>(row({5.0}), n);
  EXPECT_EQ(n, row({5.0})) << "one sample: unchanged";
}

// Ppo::minibatch_loss reports exactly what the functions give on its own log-probabilities and
// values (recomputed here from the networks' outputs).
TEST(PpoLosses, PpoMinibatchLossIsBuiltFromTheseFunctions) {
  PpoConfig c;
  c.actor = {"simba", 4, 1};
  c.critic = {"simba", 6, 1};
  c.gamma = 0.9;
  c.num_envs = 1;
  c.rollout_steps = 8;
  c.minibatch_size = 8;
  c.value_clip = 0.1;
  c.mean_bound_coef = 0.5;
  c.init_log_std = -0.3;
  Ppo<double> agent(3, 2, c);
  Rng rng(5);
  const Index b = 8;
  M obs(3, b), action(2, b), old_logp(1, b), adv(1, b), ret(1, b), old_v(1, b);
  for (Index k = 0; k < obs.size(); ++k) obs(k) = uniform(rng, -2.0, 2.0);
  for (Index k = 0; k < action.size(); ++k) action(k) = uniform(rng, -3.0, 3.0);
  for (Index j = 0; j < b; ++j) {
    old_logp(0, j) = uniform(rng, -4.0, -1.0);
    adv(0, j) = uniform(rng, -1.0, 1.0);
    ret(0, j) = uniform(rng, -1.0, 1.0);
    old_v(0, j) = uniform(rng, -1.0, 1.0);
  }
  auto& store = agent.actor().params();
  store.value(store.find("actor.mean.bias")) << 1.2, -0.9;  // some means beyond +-1: a bound loss
  const PpoLosses l = agent.minibatch_loss(obs, action, old_logp, adv, ret, old_v, false);

  const M mean = agent.actor().infer_mean(obs);
  const auto log_std = agent.actor().log_std().col(0).array();
  M logp(1, b);
  for (Index j = 0; j < b; ++j) {
    const auto u = (action.col(j).array() - mean.col(j).array()) / log_std.exp();
    logp(0, j) = (-0.5 * u.square()).sum() - log_std.sum() - 2 * 0.5 * std::log(2 * M_PI);
  }
  M norm_adv;
  normalize_advantages<double>(adv, norm_adv);
  const PpoSurrogate s = ppo_clipped_surrogate<double>(logp, old_logp, norm_adv, c.clip_range);
  const double bound = mean_bound_loss<double>(mean, c.mean_bound_coef);
  EXPECT_GT(bound, 0);
  EXPECT_NEAR(l.policy_loss, s.loss + bound, 1e-12);
  EXPECT_NEAR(l.clip_fraction, s.clip_fraction, 1e-15);
  EXPECT_NEAR(l.approx_kl, s.approx_kl, 1e-12);
  EXPECT_NEAR(l.value_loss,
              ppo_value_loss<double>(agent.critic().predict(obs), ret, old_v, c.value_clip), 1e-12);
}

}  // namespace
}  // namespace ppo_losses_test
}  // namespace simba
