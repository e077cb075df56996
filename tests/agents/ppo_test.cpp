#include "simba/rl/ppo.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/gae.hpp"
#include "simba/rl/ppo_checkpoint.hpp"
#include "simba/rl/vector_env.hpp"
#include "support/gradient_check.hpp"
#include "support/trainer_agents.hpp"

namespace simba {
namespace ppo_test {
namespace {

using testing::random_matrix;

// Pendulum's sizes: 3 observations, 1 action.
constexpr Index kObs = 3, kAct = 1;

// Tiny SimBa networks (actor h4, critic h6, one block each), 2 envs x 8 steps, minibatches of 4.
PpoConfig tiny(std::uint64_t seed = 3) {
  PpoConfig c;
  c.actor = {"simba", 4, 1};
  c.critic = {"simba", 6, 1};
  c.gamma = 0.9;
  c.actor_lr = c.critic_lr = 1e-3;
  c.num_envs = 2;
  c.rollout_steps = 8;
  c.minibatch_size = 4;
  c.epochs = 2;
  c.seed = seed;
  return c;
}

// A toy environment: the observation is the step count in the episode, the reward the count after
// the step; the episode terminates when the count reaches `terminate_at` (0: never) and is
// truncated at `max_steps`. reset() draws one engine output (so the engine's use is visible).
struct CountingEnv {
  int terminate_at = 0, max_steps = 3;
  int nan_reward_at = 0;  // the count whose reward is NaN (0: none)
  int count = 0;
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(1);
  int observation_dim() const { return 1; }
  int action_dim() const { return 1; }
  int max_episode_steps() const { return max_steps; }
  bool can_terminate() const { return terminate_at > 0; }
  void reset(Rng& rng, Eigen::VectorXd& observation) {
    rng();
    count = 0;
    obs(0) = 0;
    observation = obs;
  }
  envs::StepResult step(const Eigen::VectorXd& action, Eigen::VectorXd& observation) {
    ++count;
    obs(0) = count + action(0);
    const bool term = terminate_at > 0 && count == terminate_at;
    const double reward = count == nan_reward_at ? std::nan("") : static_cast<double>(count);
    observation = obs;
    return {reward, term, !term && count >= max_steps};
  }
};

// GAE over 2 environments x 3 steps: env 0 is truncated at step 1 (bootstrapping from V of its
// final observation, but not carrying the advantage across the episode boundary), env 1
// terminates at step 0 (no bootstrap); both bootstrap from next_value after the last step.
TEST(Gae, MatchesAHandComputationWithTruncationAndTermination) {
  const double g = 0.9, l = 0.8;
  Eigen::MatrixXd r(2, 3), v(2, 3), nv(2, 3), term(2, 3), done(2, 3);
  r << 1.0, 2.0, 3.0,  //
      -1.0, 0.5, 0.25;
  v << 0.5, 0.4, 0.3,  //
      0.2, 0.1, 0.7;
  // next_value: V(s_{t+1}); env 0 step 1 is V(final observation) = 5 (not v(0, 2));
  // env 1 step 0 is irrelevant (terminated), set to 99 to show it is ignored.
  nv << 0.4, 5.0, 0.6,  //
      99.0, 0.7, 0.9;
  term << 0, 0, 0,  //
      1, 0, 0;
  done << 0, 1, 0,  //
      1, 0, 0;
  Eigen::MatrixXd adv, ret;
  compute_gae<double>(r, v, nv, term, done, g, l, adv, ret);

  // Env 0, backwards: step 2 bootstraps from 0.6; step 1 ends the episode (truncated): delta
  // only, with V(final) = 5; step 0 chains into step 1.
  const double d02 = 3.0 + g * 0.6 - 0.3, a02 = d02;
  const double d01 = 2.0 + g * 5.0 - 0.4, a01 = d01;
  const double d00 = 1.0 + g * 0.4 - 0.5, a00 = d00 + g * l * a01;
  // Env 1: step 2 bootstraps from 0.9, step 1 chains, step 0 terminates (no bootstrap, no chain).
  const double d12 = 0.25 + g * 0.9 - 0.7, a12 = d12;
  const double d11 = 0.5 + g * 0.7 - 0.1, a11 = d11 + g * l * a12;
  const double a10 = -1.0 - 0.2;
  Eigen::MatrixXd expected(2, 3);
  expected << a00, a01, a02,  //
      a10, a11, a12;
  EXPECT_LE((adv - expected).cwiseAbs().maxCoeff(), 1e-12) << adv;
  EXPECT_LE((ret - (expected + v)).cwiseAbs().maxCoeff(), 1e-12);

  // lambda = 0 is one-step TD, lambda = 1 with gamma = 1 the undiscounted return to the end.
  compute_gae<double>(r, v, nv, term, done, g, 0.0, adv, ret);
  EXPECT_NEAR(adv(0, 0), d00, 1e-12);
  Eigen::MatrixXd chained(1, 3);  // next_value(t) = value(t + 1), then V(last) = 0.9
  chained << 0.1, 0.7, 0.9;
  compute_gae<double>(r.row(1), v.row(1), chained, Eigen::MatrixXd::Zero(1, 3),
                      Eigen::MatrixXd::Zero(1, 3), 1.0, 1.0, adv, ret);
  EXPECT_NEAR(ret(0, 0), -1.0 + 0.5 + 0.25 + 0.9, 1e-12);

  EXPECT_THROW(compute_gae<double>(r, v, nv.leftCols(2), term, done, g, l, adv, ret),
               std::invalid_argument);
  try {
    compute_gae<double>(r, v, nv, term, done, 1.5, l, adv, ret);
    ADD_FAILURE() << "gamma 1.5 must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "compute_gae: gamma must be in [0, 1]");
  }
}

TEST(VectorEnv, StepsInLockstepAutoResetsAndKeepsTheFinalObservation) {
  std::vector<CountingEnv> envs(2);
  envs[0].max_steps = 3;     // truncated at step 3
  envs[1].terminate_at = 2;  // terminated at step 2
  envs[1].max_steps = 10;
  VectorEnv<CountingEnv> venv(std::move(envs), 5);
  EXPECT_THROW(venv.step(Eigen::MatrixXd::Zero(1, 2)), std::logic_error);
  venv.reset();
  try {
    venv.step(Eigen::MatrixXd::Zero(1, 3));
    ADD_FAILURE() << "a wrong action shape must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "VectorEnv::step: actions has shape 1x3, expected 1x2");
  }
  const Eigen::MatrixXd a = Eigen::MatrixXd::Constant(1, 2, 0.5);
  venv.step(a);  // counts 1, 1
  EXPECT_EQ(venv.observations()(0, 0), 1.5);
  EXPECT_EQ(venv.observations()(0, 1), 1.5);
  EXPECT_EQ(venv.terminated().sum() + venv.truncated().sum(), 0.0);
  venv.step(a);  // counts 2, 2: env 1 terminates and restarts
  EXPECT_EQ(venv.terminated()(0, 1), 1.0);
  EXPECT_EQ(venv.truncated()(0, 1), 0.0);
  EXPECT_EQ(venv.final_observations()(0, 1), 2.5);
  EXPECT_EQ(venv.observations()(0, 1), 0.0);  // the next episode's first observation
  EXPECT_EQ(venv.observations()(0, 0), 2.5);
  venv.step(a);  // counts 3, 1: env 0 is truncated and restarts
  EXPECT_EQ(venv.truncated()(0, 0), 1.0);
  EXPECT_EQ(venv.terminated()(0, 0), 0.0);
  EXPECT_EQ(venv.final_observations()(0, 0), 3.5);
  EXPECT_EQ(venv.observations()(0, 0), 0.0);
  EXPECT_EQ(venv.rewards()(0, 0), 3.0);
  EXPECT_EQ(venv.rewards()(0, 1), 1.0);
  ASSERT_EQ(venv.finished_returns().size(), 2u);
  EXPECT_EQ(venv.finished_returns()[0], 1.0 + 2.0);        // env 1's episode ended first
  EXPECT_EQ(venv.finished_returns()[1], 1.0 + 2.0 + 3.0);  // then env 0's
  EXPECT_EQ(venv.finished_lengths()[1], 3);
  venv.clear_finished();
  EXPECT_TRUE(venv.finished_returns().empty());

  // The engine is used by every reset, in index order: 2 (reset) + 2 (auto-resets) draws.
  Rng expected(5);
  for (int k = 0; k < 4; ++k) expected();
  EXPECT_EQ(venv.rng(), expected);
}

// The total minibatch loss (policy - entropy_coef H + value) and its gradients wrt both networks
// against central differences, with old log-probabilities and old values chosen so that samples
// fall in the clipped and the unclipped regions of the ratio and of the value clip.
TEST(Ppo, MinibatchLossGradientsMatchFiniteDifferences) {
  PpoConfig c = tiny();
  c.entropy_coef = 0.05;
  c.value_clip = 0.2;
  c.init_log_std = -0.3;
  Ppo<double> agent(kObs, kAct, c);
  Rng rng(6);
  const Index b = 8;
  agent.actor().params().values() += 0.3 * random_matrix(agent.actor().params().size(), 1, rng);
  agent.critic().params().values() += 0.3 * random_matrix(agent.critic().params().size(), 1, rng);
  const Eigen::MatrixXd obs = random_matrix(kObs, b, rng), action = random_matrix(kAct, b, rng);
  const Eigen::MatrixXd adv = random_matrix(1, b, rng), ret = random_matrix(1, b, rng);
  // Current log-probabilities, then old ones offset so that log ratios are +-0.6 (outside the
  // clip range [log 0.8, log 1.2]) or +-0.05 (inside), for both signs of the advantage.
  agent.minibatch_loss(obs, action, Eigen::MatrixXd::Zero(1, b), adv, ret, ret, false);
  Eigen::MatrixXd current(1, b);
  {
    const Eigen::MatrixXd mean = agent.actor().forward(obs);
    const double ls = agent.actor().log_std()(0, 0);
    for (Index j = 0; j < b; ++j) {
      const double u = (action(0, j) - mean(0, j)) / std::exp(ls);
      current(0, j) = -0.5 * u * u - ls - 0.5 * std::log(2 * M_PI);
    }
  }
  Eigen::MatrixXd offset(1, b);
  offset << 0.6, -0.6, 0.05, -0.05, 0.6, -0.6, 0.05, -0.05;
  const Eigen::MatrixXd old_lp = current - offset;
  // Old values: far from V (clipped region) for half the samples, near V for the others.
  const Eigen::MatrixXd v = agent.critic().predict(obs);
  Eigen::MatrixXd voff(1, b);
  voff << 0.5, -0.5, 0.05, -0.05, -0.5, 0.5, -0.05, 0.05;
  const Eigen::MatrixXd old_v = v - voff;

  const auto total = [&](bool accumulate) {
    const PpoLosses l = agent.minibatch_loss(obs, action, old_lp, adv, ret, old_v, accumulate);
    return l.policy_loss - c.entropy_coef * l.entropy + l.value_loss;
  };
  const PpoLosses l = agent.minibatch_loss(obs, action, old_lp, adv, ret, old_v, false);
  EXPECT_NEAR(l.clip_fraction, 0.5, 1e-12);  // the +-0.6 half

  const double h = 1e-6;
  const auto check = [&](ParameterStore<double>& store, const char* what) {
    agent.actor().params().zero_grad();
    agent.critic().params().zero_grad();
    total(true);
    const Eigen::VectorXd analytic = store.grads();
    ASSERT_GT(analytic.cwiseAbs().maxCoeff(), 0.0) << what;
    double worst = 0;
    for (Index k = 0; k < store.size(); ++k) {
      const double original = store.values()(k);
      store.values()(k) = original + h;
      const double up = total(false);
      store.values()(k) = original - h;
      const double down = total(false);
      store.values()(k) = original;
      worst = std::max(worst, testing::relative_error(analytic(k), (up - down) / (2 * h)));
    }
    EXPECT_LE(worst, 1e-6) << what << " over " << store.size() << " parameters";
  };
  check(agent.actor().params(), "actor");
  check(agent.critic().params(), "critic");

  // In the clipped region the policy gradient vanishes: with every ratio clipped and entropy off,
  // the actor's gradient is zero.
  PpoConfig no_ent = c;
  no_ent.entropy_coef = 0;
  Ppo<double> clipped(kObs, kAct, no_ent);
  clipped.actor().params().values() = agent.actor().params().values();
  clipped.critic().params().values() = agent.critic().params().values();
  Eigen::MatrixXd far(1, b);
  for (Index j = 0; j < b; ++j) far(0, j) = adv(0, j) > 0 ? 0.6 : -0.6;  // r A beyond the clip
  clipped.actor().params().zero_grad();
  clipped.minibatch_loss(obs, action, current - far, Eigen::MatrixXd::Ones(1, b) + 0 * adv, ret,
                         old_v, true);
  // With all-equal advantages normalisation makes them 0: the policy gradient is exactly zero.
  EXPECT_EQ(clipped.actor().params().grads().cwiseAbs().maxCoeff(), 0.0);
}

TEST(Ppo, AdvantagesAreNormalisedPerMinibatch) {
  Ppo<double> agent(kObs, kAct, tiny());
  Rng rng(8);
  const Index b = 6;
  const Eigen::MatrixXd obs = random_matrix(kObs, b, rng), action = random_matrix(kAct, b, rng);
  const Eigen::MatrixXd adv = random_matrix(1, b, rng), ret = random_matrix(1, b, rng);
  const Eigen::MatrixXd old_lp = Eigen::MatrixXd::Constant(1, b, -1.0);
  const auto grads_for = [&](Ppo<double>& a, const Eigen::MatrixXd& advantage) {
    a.actor().params().zero_grad();
    a.critic().params().zero_grad();
    const double loss =
        a.minibatch_loss(obs, action, old_lp, advantage, ret, ret, true).policy_loss;
    return std::make_pair(loss, Eigen::VectorXd(a.actor().params().grads()));
  };
  // An affine map with positive slope of the advantages changes nothing once normalised ...
  const auto [l1, g1] = grads_for(agent, adv);
  const auto [l2, g2] = grads_for(agent, 3.0 * adv.array() + 2.0);
  // (to the 1e-8 added to the std)
  EXPECT_NEAR(l1, l2, 1e-7);
  EXPECT_LE((g1 - g2).cwiseAbs().maxCoeff(), 1e-7);
  // ... and the normalised advantages have mean 0 and unbiased std 1: the loss equals the one
  // with hand-normalised advantages and normalisation off.
  PpoConfig off = tiny();
  off.normalize_advantage = false;
  Ppo<double> raw(kObs, kAct, off);
  raw.actor().params().values() = agent.actor().params().values();
  raw.critic().params().values() = agent.critic().params().values();
  const double mu = adv.mean();
  const double sd = std::sqrt((adv.array() - mu).square().sum() / (b - 1));
  const auto [l3, g3] = grads_for(raw, ((adv.array() - mu) / (sd + 1e-8)).matrix());
  EXPECT_NEAR(l1, l3, 1e-12);
  EXPECT_LE((g1 - g3).cwiseAbs().maxCoeff(), 1e-12);
  const auto [l4, g4] = grads_for(raw, 3.0 * adv.array() + 2.0);
  EXPECT_GT(std::abs(l4 - l1), 1e-3);
}

TEST(Ppo, GradientNormClippingRescalesToTheBound) {
  Ppo<double> agent(kObs, kAct, tiny());  // max_grad_norm 0.5
  auto& store = agent.actor().params();
  store.grads().setConstant(1.0);
  const double before = std::sqrt(static_cast<double>(store.size()));
  EXPECT_NEAR(agent.clip_grad_norm(store), before, 1e-12);
  EXPECT_NEAR(store.grads().norm(), 0.5 * before / (before + 1e-6), 1e-12);
  EXPECT_NEAR(store.grads()(0), store.grads()(1), 1e-15);  // direction kept
  store.grads().setConstant(0.01);                         // below the bound: unchanged
  agent.clip_grad_norm(store);
  EXPECT_TRUE((store.grads().array() == 0.01).all());
  PpoConfig none = tiny();
  none.max_grad_norm = 0;  // disabled
  Ppo<double> unclipped(kObs, kAct, none);
  unclipped.critic().params().grads().setConstant(10.0);
  unclipped.clip_grad_norm(unclipped.critic().params());
  EXPECT_TRUE((unclipped.critic().params().grads().array() == 10.0).all());
}

// The mean's bound loss (mean_bound_coef): coef * mean_j sum_i max(|mean_ij| - 1, 0)^2 added to the
// policy loss, with its gradient; nothing changes while every mean is inside [-1, 1].
TEST(Ppo, MeanBoundLossPenalisesOnlyMeansBeyondTheActionRange) {
  PpoConfig c = tiny();
  c.mean_bound_coef = 0.7;
  Ppo<double> bounded(kObs, kAct, c);
  PpoConfig off = c;
  off.mean_bound_coef = 0;
  Ppo<double> free(kObs, kAct, off);
  Rng rng(9);
  const Index b = 16;
  const Eigen::MatrixXd obs = random_matrix(kObs, b, rng), action = random_matrix(kAct, b, rng);
  const Eigen::MatrixXd adv = random_matrix(1, b, rng), ret = random_matrix(1, b, rng);
  const Eigen::MatrixXd old_lp = Eigen::MatrixXd::Constant(1, b, -1.0);
  const auto loss = [&](Ppo<double>& a, bool accumulate) {
    a.actor().params().zero_grad();
    a.critic().params().zero_grad();
    return a.minibatch_loss(obs, action, old_lp, adv, ret, ret, accumulate).policy_loss;
  };
  // The initial means (orthogonal gain 0.01) are inside the range: identical losses and gradients.
  free.actor().params().values() = bounded.actor().params().values();
  ASSERT_LT(bounded.actor().forward(obs).cwiseAbs().maxCoeff(), 1.0);
  EXPECT_EQ(loss(bounded, true), loss(free, true));
  EXPECT_TRUE(bounded.actor().params().grads() == free.actor().params().grads());

  // Larger weights spread the means beyond +-1: the smallest scale of a random perturbation that
  // puts some means outside the range and keeps some inside.
  const Eigen::VectorXd initial = bounded.actor().params().values();
  const Eigen::VectorXd direction = random_matrix(initial.size(), 1, rng);
  Eigen::MatrixXd mean;
  for (double scale = 0.25; scale < 100; scale *= 1.25) {
    bounded.actor().params().values() = initial + scale * direction;
    mean = bounded.actor().forward(obs);
    const auto outside = (mean.array().abs() > 1.0).count();
    if (outside > 0 && outside < b) break;
  }
  free.actor().params().values() = bounded.actor().params().values();
  const Eigen::ArrayXXd excess = (mean.array().abs() - 1.0).max(0.0);
  ASSERT_GT((excess > 0).count(), 0);
  ASSERT_GT((excess == 0).count(), 0);
  EXPECT_NEAR(loss(bounded, false) - loss(free, false),
              c.mean_bound_coef * excess.square().sum() / static_cast<double>(b), 1e-12);

  // Its gradient: central differences of the policy loss over the actor's parameters.
  loss(bounded, true);
  const Eigen::VectorXd analytic = bounded.actor().params().grads();
  auto& values = bounded.actor().params().values();
  const double h = 1e-6;
  double worst = 0;
  for (Index k = 0; k < values.size(); ++k) {
    const double original = values(k);
    values(k) = original + h;
    const double up = loss(bounded, false);
    values(k) = original - h;
    const double down = loss(bounded, false);
    values(k) = original;
    worst = std::max(worst, testing::relative_error(analytic(k), (up - down) / (2 * h)));
  }
  EXPECT_LE(worst, 1e-6);
  // It pulls the means back towards the range: a gradient step lowers the total excess.
  const double before = excess.square().sum();
  values -= 1e-3 * (analytic - [&] {
              loss(free, true);
              return Eigen::VectorXd(free.actor().params().grads());
            }());
  EXPECT_LT((bounded.actor().forward(obs).array().abs() - 1.0).max(0.0).square().sum(), before);
}

VectorEnv<envs::Pendulum> pendulums(Index n, std::uint64_t seed) {
  return VectorEnv<envs::Pendulum>(std::vector<envs::Pendulum>(static_cast<std::size_t>(n)), seed);
}

void expect_same_state(const Ppo<double>& a, const Ppo<double>& b) {
  EXPECT_TRUE(a.actor().params().values() == b.actor().params().values());
  EXPECT_TRUE(a.critic().params().values() == b.critic().params().values());
  EXPECT_TRUE(a.actor_optimizer().exp_avg() == b.actor_optimizer().exp_avg());
  EXPECT_TRUE(a.critic_optimizer().exp_avg_sq() == b.critic_optimizer().exp_avg_sq());
  EXPECT_EQ(a.actor_optimizer().step_count(), b.actor_optimizer().step_count());
  EXPECT_TRUE(a.rsnorm().mean() == b.rsnorm().mean());
  EXPECT_TRUE(a.rsnorm().var() == b.rsnorm().var());
  EXPECT_EQ(a.rsnorm().count(), b.rsnorm().count());
  EXPECT_EQ(a.rng(), b.rng());
  EXPECT_EQ(a.updates(), b.updates());
  EXPECT_EQ(a.steps(), b.steps());
}

// The rollout's bookkeeping on Pendulum truncated every 5 steps: values, next values (V of the
// final observation at truncation, V of the next step otherwise), GAE, and determinism for a seed.
TEST(Ppo, CollectAndUpdateAreDeterministicForASeed) {
  const auto train = [](Ppo<double>& agent, VectorEnv<envs::Pendulum>& venv, int iterations) {
    for (int k = 0; k < iterations; ++k) {
      agent.collect(venv);
      agent.update();
    }
  };
  std::vector<envs::Pendulum> short_eps(2, envs::Pendulum(5));
  VectorEnv<envs::Pendulum> venv(std::move(short_eps), 1);
  Ppo<double> agent(kObs, kAct, tiny());
  agent.collect(venv);
  const Index n = 2, t_len = 8;
  EXPECT_EQ(agent.steps(), n * t_len);
  // Steps 4 (5th) of each env are truncations; next_value there is V(final obs) != V(s_{t+1}).
  for (Index i = 0; i < n; ++i) {
    EXPECT_EQ(agent.rollout_done()(0, 4 * n + i), 1.0);
    EXPECT_EQ(agent.rollout_terminated()(0, 4 * n + i), 0.0);
    EXPECT_NE(agent.rollout_next_values()(0, 4 * n + i), agent.rollout_values()(0, 5 * n + i));
    EXPECT_EQ(agent.rollout_next_values()(0, 2 * n + i), agent.rollout_values()(0, 3 * n + i));
  }
  Eigen::MatrixXd adv, ret;
  using Map = Eigen::Map<const Eigen::MatrixXd>;
  compute_gae<double>(Map(agent.rollout_rewards().data(), n, t_len),
                      Map(agent.rollout_values().data(), n, t_len),
                      Map(agent.rollout_next_values().data(), n, t_len),
                      Map(agent.rollout_terminated().data(), n, t_len),
                      Map(agent.rollout_done().data(), n, t_len), 0.9, 0.95, adv, ret);
  EXPECT_TRUE(adv == agent.advantages());
  const PpoUpdateStats s = agent.update();
  EXPECT_EQ(s.minibatches, 2 * 16 / 4);
  EXPECT_EQ(agent.rsnorm().count(), RunningNorm<double>::kInitialCount + 16);
  EXPECT_THROW(agent.update(), std::logic_error);  // the rollout is used up

  Ppo<double> a(kObs, kAct, tiny(4)), b(kObs, kAct, tiny(4)), other(kObs, kAct, tiny(5));
  auto va = pendulums(2, 9), vb = pendulums(2, 9), vo = pendulums(2, 9);
  train(a, va, 2);
  train(b, vb, 2);
  train(other, vo, 2);
  expect_same_state(a, b);
  EXPECT_FALSE(a.actor().params().values() == other.actor().params().values());
}

// lr_anneal_steps: each update runs at lr * (1 - steps before its rollout / lr_anneal_steps).
TEST(Ppo, LearningRatesAnnealLinearly) {
  PpoConfig c = tiny();
  c.lr_anneal_steps = 64;  // 4 rollouts of 2 x 8 steps
  Ppo<double> agent(kObs, kAct, c);
  auto venv = pendulums(2, 3);
  for (const double frac : {1.0, 0.75, 0.5}) {
    agent.collect(venv);
    agent.update();
    EXPECT_DOUBLE_EQ(agent.actor_optimizer().lr(), 1e-3 * frac);
    EXPECT_DOUBLE_EQ(agent.critic_optimizer().lr(), 1e-3 * frac);
  }
}

TEST(Ppo, CheckpointRoundTripAndBitExactResume) {
  const auto train = [](Ppo<double>& agent, VectorEnv<envs::Pendulum>& venv, int iterations) {
    for (int k = 0; k < iterations; ++k) {
      agent.collect(venv);
      agent.update();
    }
  };
  Ppo<double> straight(kObs, kAct, tiny(11));
  auto v1 = pendulums(2, 21);
  train(straight, v1, 3);

  Ppo<double> first(kObs, kAct, tiny(11));
  auto v2 = pendulums(2, 21);
  train(first, v2, 1);
  std::stringstream image;
  save_agent(image, first);
  Ppo<double> resumed(kObs, kAct, tiny(11));
  load_agent(image, resumed);
  expect_same_state(resumed, first);
  train(resumed, v2, 2);
  expect_same_state(resumed, straight);

  // A truncated image is refused and leaves the agent unchanged.
  std::stringstream full;
  save_agent(full, first);
  const std::string bytes = full.str();
  testing::expect_load_refused(resumed, bytes.substr(0, bytes.size() / 2));
  expect_same_state(resumed, straight);

  // Another architecture is refused, naming the field, and leaves the agent unchanged; another
  // training setting loads (staged_agent_checkpoint.hpp, is_training_field).
  PpoConfig other = tiny(11);
  other.critic.hidden += 8;
  Ppo<double> different(kObs, kAct, other);
  testing::expect_load_refused(different, bytes, "critic.hidden");
  EXPECT_EQ(different.rng(), Ppo<double>(kObs, kAct, other).rng());
  PpoConfig clipped = tiny(11);
  clipped.clip_range = 0.3;
  Ppo<double> retrained(kObs, kAct, clipped);
  std::stringstream again(bytes);
  EXPECT_NO_THROW(load_agent(again, retrained));
  EXPECT_EQ(parameter_checksum(retrained), parameter_checksum(first));
}

TEST(Ppo, BadInputsThrowPreciseMessages) {
  const auto message = [](const PpoConfig& c) {
    try {
      Ppo<double> agent(kObs, kAct, c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no exception)");
  };
  PpoConfig c = tiny();
  c.minibatch_size = 5;
  EXPECT_EQ(message(c), "PpoConfig: minibatch_size (5) must divide num_envs * rollout_steps (16)");
  c = tiny();
  c.clip_range = 1.5;
  EXPECT_EQ(message(c), "PpoConfig: clip_range must be in (0, 1), got 1.5");
  c = tiny();
  c.gamma.reset();
  EXPECT_NE(message(c).find("PpoConfig.gamma is unset"), std::string::npos);
  c = tiny();
  c.actor.arch = "cnn";
  EXPECT_EQ(message(c), "PpoConfig.actor: arch must be \"simba\" or \"mlp\", got \"cnn\"");

  Ppo<double> agent(kObs, kAct, tiny());
  EXPECT_THROW(agent.update(), std::logic_error);
  auto three = pendulums(3, 1);
  try {
    agent.collect(three);
    ADD_FAILURE() << "a vector environment of the wrong size must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "Ppo::collect: the vector environment has 3 environments, PpoConfig.num_envs is 2");
  }
  EXPECT_FALSE(three.started());  // refused before anything stepped
  EXPECT_THROW(agent.act(Eigen::VectorXd::Zero(2), true), std::invalid_argument);
  const Rng before = agent.rng();
  EXPECT_THROW(agent.act(Eigen::VectorXd::Constant(kObs, NAN), false), std::domain_error);
  EXPECT_EQ(agent.rng(), before);
  const Eigen::VectorXd a = agent.act(Eigen::VectorXd::Constant(kObs, 100.0), false);
  EXPECT_TRUE((a.array().abs() <= 1.0).all());
  EXPECT_THROW(
      agent.minibatch_loss(Eigen::MatrixXd::Zero(kObs, 2), Eigen::MatrixXd::Zero(kAct, 3),
                           Eigen::MatrixXd::Zero(1, 2), Eigen::MatrixXd::Zero(1, 2),
                           Eigen::MatrixXd::Zero(1, 2), Eigen::MatrixXd::Zero(1, 2), false),
      std::invalid_argument);
}

// Issue 23 item 4: a NaN reward went into the rollout and turned the value network to NaN in the
// next update (and its checkpoint was then refused by the loader); a collect() that threw left
// steps() advanced by the partial rollout. Now collect() refuses the reward, naming the
// environment and the step, and leaves steps(), updates() and the engine as before the call, with
// the rollout incomplete (update() refuses it).
TEST(Ppo, CollectRefusesANonFiniteRewardAndKeepsItsCounters) {
  const auto make_envs = [](int nan_at) {
    std::vector<CountingEnv> envs(2);
    for (auto& e : envs) e.max_steps = 100;
    envs[1].nan_reward_at = nan_at;  // env 1's third step (rollout step 2) when nan_at = 3
    return VectorEnv<CountingEnv>(std::move(envs), 5);
  };
  Ppo<double> agent(1, 1, tiny());
  auto good = make_envs(0);
  agent.collect(good);
  agent.update();
  ASSERT_EQ(agent.steps(), 16);
  const Rng rng = agent.rng();
  const auto actor = agent.actor().params().values();
  const auto critic = agent.critic().params().values();
  auto bad = make_envs(3);
  try {
    agent.collect(bad);
    ADD_FAILURE() << "a NaN reward was collected";
  } catch (const std::domain_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "Ppo::collect: environment 1 returned a reward that is not finite in the agent's "
              "scalar (nan, times reward_scale 1) at rollout step 2 of 8; the rollout is "
              "incomplete (collect again before update()), steps(), updates() and the agent's "
              "engine are as before the call");
  }
  EXPECT_EQ(agent.steps(), 16);
  EXPECT_EQ(agent.updates(), 1);
  EXPECT_EQ(agent.rng(), rng);
  EXPECT_FALSE(agent.rollout_ready());
  EXPECT_THROW(agent.update(), std::logic_error);
  EXPECT_EQ(agent.actor().params().values(), actor);
  EXPECT_EQ(agent.critic().params().values(), critic);
  // A clean collect afterwards counts only its own steps.
  auto again = make_envs(0);
  agent.collect(again);
  EXPECT_EQ(agent.steps(), 32);
  agent.update();
  EXPECT_TRUE(agent.critic().params().values().allFinite());
}

// Issue 23 item 4: with a bad network state (here NaN parameters, as a NaN update would leave
// them) act() returned NaN actions and collect() sent them to the environments. Both refuse, saying
// that the actor produced them; nothing changes (the engine included), and collect() steps no
// environment. A non-finite observation was already refused by act() (std::domain_error).
TEST(Ppo, ActAndCollectRefuseANonFiniteActionFromTheActor) {
  Ppo<double> agent(kObs, kAct, tiny());
  try {
    agent.act(Eigen::VectorXd::Constant(kObs, std::numeric_limits<double>::infinity()), true);
    ADD_FAILURE() << "an infinite observation was taken";
  } catch (const std::domain_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "Ppo::act: observation contains NaN or infinite values (or values beyond the range "
              "of the agent's scalar); nothing changed");
  }
  agent.actor().params().values()(0) = std::numeric_limits<double>::quiet_NaN();
  const Rng rng = agent.rng();
  for (const bool deterministic : {true, false}) {
    try {
      agent.act(Eigen::VectorXd::Ones(kObs), deterministic);
      ADD_FAILURE() << "a NaN action was returned";
    } catch (const std::domain_error& e) {
      EXPECT_EQ(std::string(e.what()),
                "Ppo::act: the actor produced a non-finite action (nan) from a finite "
                "observation: the networks' state is bad (non-finite parameters or log-std); "
                "nothing changed");
    }
    EXPECT_EQ(agent.rng(), rng);
  }
  auto venv = pendulums(2, 3);
  venv.reset();
  const Eigen::MatrixXd obs = venv.observations();
  try {
    agent.collect(venv);
    ADD_FAILURE() << "a NaN action was sent to the environments";
  } catch (const std::domain_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "Ppo::collect: the actor produced a non-finite action (nan) for environment 0 at "
              "rollout step 0 of 8: the networks' state is bad (non-finite parameters or "
              "log-std); the rollout is incomplete (collect again before update()), steps(), "
              "updates() and the agent's engine are as before the call");
  }
  EXPECT_EQ(venv.observations(), obs);  // no environment was stepped
  EXPECT_EQ(agent.steps(), 0);
  EXPECT_EQ(agent.rng(), rng);
  EXPECT_FALSE(agent.rollout_ready());
}

}  // namespace
}  // namespace ppo_test
}  // namespace simba
