#include "simba/rl/td3.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/td3_checkpoint.hpp"
#include "support/gradient_check.hpp"
#include "support/trainer_agents.hpp"

namespace simba {
namespace td3_test {
namespace {

using testing::random_matrix;

constexpr Index kObs = 3, kAct = 2;

// Tiny SimBa networks (actor h4, critic h6, one block each), gamma 0.9, lr 1e-3.
Td3Config tiny(std::uint64_t seed = 3) {
  Td3Config c;
  c.actor = {"simba", 4, 1};
  c.critic = {"simba", 6, 1};
  c.gamma = 0.9;
  c.actor_lr = c.critic_lr = 1e-3;
  c.tau = 0.05;
  c.seed = seed;
  return c;
}

// A batch of raw transitions, fixed by `seed`; the last transition terminates.
template <typename Scalar>
struct Batch {
  Batch(Index b, std::uint64_t seed) {
    Rng rng(seed);
    obs = (2.0 * random_matrix(kObs, b, rng)).cast<Scalar>();
    action = random_matrix(kAct, b, rng).array().tanh().matrix().cast<Scalar>();
    reward = random_matrix(1, b, rng).cast<Scalar>();
    next_obs = (2.0 * random_matrix(kObs, b, rng)).cast<Scalar>();
    terminated = Matrix<Scalar>::Zero(1, b);
    terminated(0, b - 1) = 1;
  }
  Matrix<Scalar> obs, action, reward, next_obs, terminated;
};

// Observes a few raw observations, so that RSNorm is not the identity.
template <typename Scalar>
void warm_rsnorm(Td3<Scalar>& agent) {
  Rng rng(99);
  for (int k = 0; k < 8; ++k)
    agent.observe(1.5 * random_matrix(kObs, 1, rng) + Eigen::VectorXd::Ones(kObs));
}

template <typename Scalar>
void expect_same_state(const Td3<Scalar>& a, const Td3<Scalar>& b) {
  const auto s = td3_state(a), t = td3_state(b);
  EXPECT_EQ(s.actor, t.actor);
  EXPECT_EQ(s.target_actor, t.target_actor);
  EXPECT_EQ(s.actor_opt.exp_avg, t.actor_opt.exp_avg);
  EXPECT_EQ(s.actor_opt.exp_avg_sq, t.actor_opt.exp_avg_sq);
  EXPECT_EQ(s.actor_opt.step, t.actor_opt.step);
  ASSERT_EQ(s.critics.size(), t.critics.size());
  for (std::size_t i = 0; i < s.critics.size(); ++i) {
    EXPECT_EQ(s.critics[i], t.critics[i]);
    EXPECT_EQ(s.targets[i], t.targets[i]);
    EXPECT_EQ(s.critic_opts[i].exp_avg, t.critic_opts[i].exp_avg);
    EXPECT_EQ(s.critic_opts[i].exp_avg_sq, t.critic_opts[i].exp_avg_sq);
    EXPECT_EQ(s.critic_opts[i].step, t.critic_opts[i].step);
  }
  EXPECT_EQ(s.rsnorm.mean, t.rsnorm.mean);
  EXPECT_EQ(s.rsnorm.var, t.rsnorm.var);
  EXPECT_EQ(s.rsnorm.count, t.rsnorm.count);
  EXPECT_TRUE(s.rng == t.rng);
  EXPECT_EQ(s.updates, t.updates);
  EXPECT_EQ(s.actor_updates, t.actor_updates);
  EXPECT_EQ(parameter_checksum(a), parameter_checksum(b));
}

TEST(Td3Config, DefaultsAreTd3sAndDdpgIsAConfiguration) {
  const Td3Config c;
  EXPECT_EQ(c.num_critics, 2);
  EXPECT_EQ(c.policy_delay, 2);
  EXPECT_EQ(c.exploration_noise, 0.1);
  EXPECT_EQ(c.target_noise, 0.2);
  EXPECT_EQ(c.target_noise_clip, 0.5);
  EXPECT_EQ(c.tau, 5e-3);
  EXPECT_EQ(c.actor_lr, 1e-4);
  EXPECT_EQ(c.critic_weight_decay, 1e-2);
  EXPECT_EQ(c.critic.hidden, 512);
  EXPECT_EQ(c.actor.hidden, 128);
  const Td3Config d = ddpg_config();
  EXPECT_EQ(d.num_critics, 1);
  EXPECT_EQ(d.policy_delay, 1);
  EXPECT_EQ(d.target_noise, 0.0);
  EXPECT_EQ(d.exploration_noise, 0.1);
  EXPECT_NO_THROW(validate(c));
  EXPECT_NO_THROW(validate(d));
  Td3Config bad = tiny();
  bad.policy_delay = 0;
  EXPECT_THROW(validate(bad), std::invalid_argument);
  bad = tiny();
  bad.num_critics = 3;
  EXPECT_THROW(Td3<double>(kObs, kAct, bad), std::invalid_argument);
  bad = tiny();
  bad.target_noise = -0.1;
  EXPECT_THROW(validate(bad), std::invalid_argument);
  bad = tiny();
  bad.gamma.reset();
  try {
    Td3<double> agent(kObs, kAct, bad);
    ADD_FAILURE() << "an unset gamma without a task must throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("gamma"), std::string::npos) << e.what();
  }
}

TEST(Td3, TargetsStartEqualToTheirNetworksWithIndependentStorage) {
  Td3<double> agent(kObs, kAct, tiny());
  EXPECT_EQ(agent.num_critics(), 2);
  EXPECT_EQ(agent.target_actor().params().values(), agent.actor().params().values());
  for (int i = 0; i < 2; ++i)
    EXPECT_EQ(agent.target_critic(i).params().values(), agent.critic(i).params().values());
  EXPECT_NE(agent.critic(0).params().values(), agent.critic(1).params().values());
  agent.actor().params().values()(0) += 1.0;
  EXPECT_NE(agent.target_actor().params().values()(0), agent.actor().params().values()(0));
}

TEST(Td3, TargetSmoothingNoiseIsClipped) {
  Td3Config c = tiny();
  c.target_noise = 2.0;  // most draws beyond the clip
  c.target_noise_clip = 0.5;
  Td3<double> agent(kObs, kAct, c);
  Matrix<double> noise;
  agent.sample_target_noise(2000, noise);
  EXPECT_EQ(noise.rows(), kAct);
  EXPECT_LE(noise.cwiseAbs().maxCoeff(), 0.5);
  EXPECT_GT((noise.array().abs() == 0.5).count(), 1000);
  EXPECT_GT((noise.array() < 0).count(), 500);
  EXPECT_GT((noise.array() > 0).count(), 500);

  Td3<double> defaults(kObs, kAct, [] {
    Td3Config d = tiny();
    d.target_noise = 0.2;
    return d;
  }());
  Rng copy = defaults.rng();
  defaults.sample_target_noise(5000, noise);
  Eigen::MatrixXd raw(kAct, 5000);
  fill_standard_normal(raw, copy);  // the same draws, unclipped
  EXPECT_EQ(noise, Eigen::MatrixXd((0.2 * raw.array()).max(-0.5).min(0.5)));
  EXPECT_NEAR(std::sqrt(noise.squaredNorm() / noise.size()), 0.2, 0.01);

  Td3<double> ddpg(kObs, kAct, [] {
    Td3Config d = ddpg_config();
    d.actor = tiny().actor;
    d.critic = tiny().critic;
    d.gamma = 0.9;
    return d;
  }());
  const Rng before = ddpg.rng();
  ddpg.sample_target_noise(7, noise);
  EXPECT_EQ(noise, Eigen::MatrixXd::Zero(kAct, 7));
  EXPECT_TRUE(ddpg.rng() == before) << "no smoothing: no draws";
}

TEST(Td3, ClippedDoubleQTargetMatchesAHandComputation) {
  Td3<double> agent(kObs, kAct, tiny());
  Rng rng(5);
  const Index b = 4;
  const Eigen::MatrixXd obs_n = random_matrix(kObs, b, rng), next_n = random_matrix(kObs, b, rng);
  const Eigen::MatrixXd action = random_matrix(kAct, b, rng).array().tanh().matrix();
  const Eigen::MatrixXd reward = random_matrix(1, b, rng);
  Eigen::MatrixXd terminated = Eigen::MatrixXd::Zero(1, b);
  terminated(0, 2) = 1;
  // Make the two target critics differ, so that the minimum picks each in some column.
  agent.target_critic(1).params().values() +=
      0.5 * random_matrix(agent.target_critic(1).params().size(), 1, rng);
  Eigen::MatrixXd noise(kAct, b);
  noise << 0.5, -0.5, 0.1, 1.5, -0.3, 0.2, -1.5, 0.0;  // 1.5 / -1.5: pushes the action past +-1

  const double loss = agent.critic_loss(obs_n, action, reward, next_n, terminated, noise, false);

  const Eigen::MatrixXd next_a =
      (agent.target_actor().predict(next_n) + noise).array().max(-1.0).min(1.0).matrix();
  Eigen::MatrixXd next_in(kObs + kAct, b);
  next_in << next_n, next_a;
  const Eigen::MatrixXd q1 = agent.target_critic(0).predict(next_in);
  const Eigen::MatrixXd q2 = agent.target_critic(1).predict(next_in);
  Eigen::MatrixXd y(1, b);
  int picks_first = 0;
  for (Index j = 0; j < b; ++j) {
    const double m = std::min(q1(0, j), q2(0, j));
    picks_first += q1(0, j) < q2(0, j);
    y(0, j) = reward(0, j) + 0.9 * (1.0 - terminated(0, j)) * m;
  }
  EXPECT_LT((agent.critic_target() - y).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(agent.critic_target()(0, 2), reward(0, 2)) << "terminated: no bootstrap";
  Eigen::MatrixXd in(kObs + kAct, b);
  in << obs_n, action;
  const double expected = (agent.critic(0).predict(in) - y).squaredNorm() / b +
                          (agent.critic(1).predict(in) - y).squaredNorm() / b;
  EXPECT_NEAR(loss, expected, 1e-12);
  EXPECT_GT(picks_first, 0);
  EXPECT_LT(picks_first, b);
}

TEST(Td3, LossGradientsMatchFiniteDifferences) {
  Td3<double> agent(kObs, kAct, tiny());
  Rng rng(6);
  const Index b = 5;
  const Eigen::MatrixXd obs_n = random_matrix(kObs, b, rng), next_n = random_matrix(kObs, b, rng);
  const Eigen::MatrixXd action = random_matrix(kAct, b, rng).array().tanh().matrix();
  const Eigen::MatrixXd reward = random_matrix(1, b, rng);
  const Eigen::MatrixXd terminated = Eigen::MatrixXd::Zero(1, b);
  const Eigen::MatrixXd noise = 0.2 * random_matrix(kAct, b, rng);
  for (int i = 0; i < 2; ++i)
    agent.critic(i).params().values() +=
        0.2 * random_matrix(agent.critic(i).params().size(), 1, rng);
  agent.actor().params().values() += 0.2 * random_matrix(agent.actor().params().size(), 1, rng);

  const double h = 1e-6;
  const auto check = [&](ParameterStore<double>& store, const auto& loss, const char* what) {
    store.zero_grad();
    loss(true);
    const Eigen::VectorXd analytic = store.grads();
    ASSERT_GT(analytic.cwiseAbs().maxCoeff(), 0.0) << what;
    double worst = 0;
    for (Index k = 0; k < store.size(); ++k) {
      const double original = store.values()(k);
      store.values()(k) = original + h;
      const double up = loss(false);
      store.values()(k) = original - h;
      const double down = loss(false);
      store.values()(k) = original;
      worst = std::max(worst, testing::relative_error(analytic(k), (up - down) / (2 * h)));
    }
    EXPECT_LE(worst, 1e-6) << what << " over " << store.size() << " parameters";
  };
  const auto critic_loss = [&](bool accumulate) {
    return agent.critic_loss(obs_n, action, reward, next_n, terminated, noise, accumulate);
  };
  check(agent.critic(0).params(), critic_loss, "critic 0");
  check(agent.critic(1).params(), critic_loss, "critic 1");
  const auto actor_loss = [&](bool accumulate) { return agent.actor_loss(obs_n, accumulate); };
  check(agent.actor().params(), actor_loss, "actor");

  // The actor loss leaves every critic's gradients alone, and is -mean Q_1(s, pi(s)).
  for (int i = 0; i < 2; ++i) agent.critic(i).params().grads().setConstant(7.0);
  const double loss = agent.actor_loss(obs_n, true);
  for (int i = 0; i < 2; ++i) EXPECT_TRUE((agent.critic(i).params().grads().array() == 7.0).all());
  Eigen::MatrixXd in(kObs + kAct, b);
  in << obs_n, agent.actor().predict(obs_n);
  EXPECT_NEAR(loss, -agent.critic(0).predict(in).mean(), 1e-12);
}

// update() against its pieces run by hand on an identical agent, bit for bit: the critics first,
// then on every 2nd update the actor (with the updated critic 1) and the Polyak update of all
// targets, which stay put otherwise.
TEST(Td3, UpdateOrderCriticsEveryStepActorAndTargetsEverySecond) {
  Td3<double> agent(kObs, kAct, tiny()), manual(kObs, kAct, tiny());
  warm_rsnorm(agent);
  warm_rsnorm(manual);
  for (int step = 1; step <= 6; ++step) {
    const Batch<double> batch(8, 100 + static_cast<std::uint64_t>(step));
    const Eigen::VectorXd actor_before = agent.actor().params().values();
    const Eigen::VectorXd target_actor_before = agent.target_actor().params().values();
    const Eigen::VectorXd critic_before = agent.critic(0).params().values();
    const Eigen::VectorXd target_before = agent.target_critic(1).params().values();
    const auto stats =
        agent.update(batch.obs, batch.action, batch.reward, batch.next_obs, batch.terminated);
    const bool policy_step = step % 2 == 0;
    EXPECT_EQ(stats.actor_updated, policy_step) << "step " << step;
    EXPECT_EQ(agent.updates(), step);
    EXPECT_EQ(agent.actor_updates(), step / 2);
    EXPECT_NE(agent.critic(0).params().values(), critic_before);
    EXPECT_EQ(agent.actor().params().values() != actor_before, policy_step) << "step " << step;
    EXPECT_EQ(agent.target_actor().params().values() != target_actor_before, policy_step);
    EXPECT_EQ(agent.target_critic(1).params().values() != target_before, policy_step);

    // The same by hand.
    const Eigen::MatrixXd obs_n = manual.rsnorm().forward(batch.obs);
    const Eigen::MatrixXd next_n = manual.rsnorm().forward(batch.next_obs);
    Matrix<double> noise;
    manual.sample_target_noise(8, noise);
    EXPECT_EQ(noise, agent.last_target_noise());
    for (int i = 0; i < 2; ++i) manual.critic(i).params().zero_grad();
    const double critic_loss = manual.critic_loss(obs_n, batch.action, batch.reward, next_n,
                                                  batch.terminated, noise, true);
    EXPECT_EQ(critic_loss, stats.critic_loss);
    for (int i = 0; i < 2; ++i) manual.critic_optimizer(i).step();
    if (policy_step) {
      manual.actor().params().zero_grad();
      EXPECT_EQ(manual.actor_loss(obs_n, true), stats.actor_loss);
      manual.actor_optimizer().step();
      const Eigen::VectorXd target_actor = manual.target_actor().params().values();
      manual.update_targets();
      EXPECT_EQ(
          manual.target_actor().params().values(),
          Eigen::VectorXd((1 - 0.05) * target_actor + 0.05 * manual.actor().params().values()));
    }
    manual.set_updates(step, step / 2);
    expect_same_state(agent, manual);
  }
}

TEST(Td3, DdpgUpdatesTheActorEveryStepWithOneCritic) {
  Td3Config c = ddpg_config();
  c.actor = tiny().actor;
  c.critic = tiny().critic;
  c.gamma = 0.9;
  Td3<float> agent(kObs, kAct, c);
  EXPECT_EQ(agent.num_critics(), 1);
  for (int step = 1; step <= 3; ++step) {
    const Batch<float> batch(8, 200 + static_cast<std::uint64_t>(step));
    const Eigen::VectorXf before = agent.actor().params().values();
    const auto stats =
        agent.update(batch.obs, batch.action, batch.reward, batch.next_obs, batch.terminated);
    EXPECT_TRUE(stats.actor_updated);
    EXPECT_NE(agent.actor().params().values(), before);
    EXPECT_EQ(agent.last_target_noise(), Eigen::MatrixXf::Zero(kAct, 8));
    EXPECT_TRUE(std::isfinite(stats.critic_loss) && std::isfinite(stats.actor_loss));
  }
}

TEST(Td3, ActAddsClippedGaussianExplorationNoise) {
  Td3<double> agent(kObs, kAct, tiny());
  warm_rsnorm(agent);
  const Eigen::VectorXd obs = Eigen::VectorXd::LinSpaced(kObs, -1.0, 2.0);
  const Eigen::VectorXd greedy = agent.act(obs, true);
  const Eigen::MatrixXd expected = agent.actor().predict(agent.rsnorm().predict(obs));
  EXPECT_EQ(greedy, Eigen::VectorXd(expected.col(0)));
  const Rng before = agent.rng();
  EXPECT_EQ(agent.act(obs, true), greedy);
  EXPECT_TRUE(agent.rng() == before) << "deterministic acting draws nothing";
  for (int k = 0; k < 50; ++k) {
    Rng copy = agent.rng();
    Eigen::VectorXd draws(kAct);
    fill_standard_normal(draws, copy);
    const Eigen::VectorXd a = agent.act(obs, false);
    EXPECT_EQ(a, Eigen::VectorXd((greedy + 0.1 * draws).array().max(-1.0).min(1.0)));
    EXPECT_TRUE(agent.rng() == copy);
  }
}

// act_batch (Sac::act_batch's contract): draws what N single calls draw, column by column, and
// leaves the engine where they would; equals the actor's batched products plus that noise,
// clipped, bit for bit; agrees with the single calls to rounding (bit for bit for one column);
// changes no RSNorm statistic.
template <typename Scalar>
void check_act_batch(double single_call_tolerance) {
  Td3<Scalar> agent(kObs, kAct, tiny());
  warm_rsnorm(agent);
  const Eigen::VectorXd mean = agent.rsnorm().mean();
  const double count = agent.rsnorm().count();
  Rng rng(31);
  for (const Index n : {1, 2, 7, 33}) {
    const Eigen::MatrixXd obs = 2.0 * random_matrix(kObs, n, rng);
    const Matrix<Scalar> greedy = agent.actor().predict(agent.rsnorm().predict(obs.cast<Scalar>()));
    for (const bool deterministic : {true, false}) {
      const Rng start = agent.rng();
      const Eigen::MatrixXd batch = agent.act_batch(obs, deterministic);
      ASSERT_EQ(batch.rows(), kAct);
      ASSERT_EQ(batch.cols(), n);
      const Rng after_batch = agent.rng();

      Rng draws = start;
      Matrix<Scalar> noise(kAct, n);
      fill_standard_normal(noise, draws);
      const auto sigma = static_cast<Scalar>(0.1);
      const Matrix<Scalar> expected =
          deterministic
              ? greedy
              : Matrix<Scalar>(
                    (greedy.array() + sigma * noise.array()).max(Scalar(-1)).min(Scalar(1)));
      EXPECT_EQ(batch, expected.template cast<double>()) << n;
      EXPECT_TRUE(after_batch == (deterministic ? start : draws)) << n;

      agent.rng() = start;
      Eigen::MatrixXd single(kAct, n);
      for (Index j = 0; j < n; ++j) single.col(j) = agent.act(obs.col(j), deterministic);
      EXPECT_TRUE(agent.rng() == after_batch) << n;
      if (n == 1)
        EXPECT_EQ(batch, single);
      else
        EXPECT_LE((batch - single).cwiseAbs().maxCoeff(), single_call_tolerance) << n;
      EXPECT_TRUE((batch.array().abs() <= 1.0).all());
    }
  }
  EXPECT_EQ(agent.rsnorm().mean(), mean);
  EXPECT_EQ(agent.rsnorm().count(), count);
}

TEST(Td3, ActBatchDrawsWhatSingleCallsDrawInDouble) { check_act_batch<double>(1e-12); }

TEST(Td3, ActBatchDrawsWhatSingleCallsDrawInFloat) { check_act_batch<float>(1e-5); }

TEST(Td3, ActBatchRefusesBadBatchesChangingNothing) {
  Td3<float> agent(kObs, kAct, tiny());
  const Rng before = agent.rng();
  const auto expect_throw = [](const auto& call, bool domain, const std::string& fragment) {
    try {
      call();
      ADD_FAILURE() << "no throw, expected " << fragment;
    } catch (const std::domain_error& e) {
      EXPECT_TRUE(domain) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    } catch (const std::invalid_argument& e) {
      EXPECT_FALSE(domain) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  Eigen::MatrixXd obs = Eigen::MatrixXd::Ones(kObs, 4);
  obs(2, 3) = 1e39;  // beyond float
  for (const bool deterministic : {true, false})
    expect_throw([&] { agent.act_batch(obs, deterministic); }, true, "Td3::act");
  obs(2, 3) = std::numeric_limits<double>::quiet_NaN();
  expect_throw([&] { agent.act_batch(obs, false); }, true, "NaN");
  obs(2, 3) = 1;
  obs(0, 3) = 3e38;  // finite in float, overflows the actor
  for (const bool deterministic : {true, false})
    expect_throw([&] { agent.act_batch(obs, deterministic); }, true, "not finite");
  expect_throw([&] { agent.act_batch(Eigen::MatrixXd::Ones(kObs + 1, 4), true); }, false,
               "Td3::act_batch: observations has shape 4x4, expected 3xB");
  expect_throw([&] { agent.act_batch(Eigen::MatrixXd(kObs, 0), true); }, false, "0 columns");
  EXPECT_TRUE(agent.rng() == before);
}

TEST(Td3, BadInputsThrowClearlyAndChangeNothing) {
  Td3<float> agent(kObs, kAct, tiny());
  const Batch<float> good(4, 7);
  agent.update(good.obs, good.action, good.reward, good.next_obs, good.terminated);
  const auto checksum = parameter_checksum(agent);
  const Rng rng = agent.rng();
  const auto expect_message = [](const auto& call, const char* type, const std::string& fragment) {
    try {
      call();
      ADD_FAILURE() << "expected " << type << " mentioning " << fragment;
    } catch (const std::invalid_argument& e) {
      EXPECT_STREQ(type, "invalid_argument") << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    } catch (const std::domain_error& e) {
      EXPECT_STREQ(type, "domain_error") << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_message(
      [&] {
        agent.update(good.obs, Eigen::MatrixXf::Zero(kAct + 1, 4), good.reward, good.next_obs,
                     good.terminated);
      },
      "invalid_argument", "Td3::update: action has shape 3x4, expected 2x4");
  expect_message(
      [&] {
        agent.update(good.obs, good.action, Eigen::MatrixXf::Zero(1, 3), good.next_obs,
                     good.terminated);
      },
      "invalid_argument", "reward has shape 1x3, expected 1x4");
  Batch<float> nan = good;
  nan.obs(1, 2) = std::numeric_limits<float>::quiet_NaN();
  expect_message(
      [&] { agent.update(nan.obs, nan.action, nan.reward, nan.next_obs, nan.terminated); },
      "domain_error", "Td3::update: obs(1, 2) is not finite");
  nan = good;
  nan.next_obs(0, 0) = std::numeric_limits<float>::infinity();
  expect_message(
      [&] { agent.update(nan.obs, nan.action, nan.reward, nan.next_obs, nan.terminated); },
      "domain_error", "next_obs(0, 0) is not finite");
  nan = good;
  nan.terminated(0, 1) = 2;
  expect_message(
      [&] { agent.update(nan.obs, nan.action, nan.reward, nan.next_obs, nan.terminated); },
      "domain_error", "terminated(0, 1) = 2.000000 is outside [0, 1]");
  Eigen::VectorXd bad_obs = Eigen::VectorXd::Zero(kObs);
  bad_obs(0) = std::nan("");
  expect_message([&] { agent.act(bad_obs, false); }, "domain_error",
                 "Td3::act: observation contains NaN");
  expect_message([&] { agent.act(Eigen::VectorXd::Zero(kObs + 1), true); }, "invalid_argument",
                 "Td3::act: observation has shape 4x1, expected 3x1");
  expect_message([&] { agent.observe(Eigen::VectorXd::Zero(2)); }, "invalid_argument",
                 "Td3::observe: observation has shape 2x1");
  EXPECT_EQ(parameter_checksum(agent), checksum);
  EXPECT_TRUE(agent.rng() == rng);
  EXPECT_EQ(agent.updates(), 1);
}

// k updates, save, load into a fresh agent, continue: the same as an uninterrupted run, bit for
// bit. k = 3 is odd, so the resumed agent must also know where it is in the policy delay.
TEST(Td3, CheckpointRoundTripAndBitExactResume) {
  const auto run = [](Td3<float>& agent, int from, int to) {
    for (int step = from; step < to; ++step) {
      Eigen::VectorXd obs = Eigen::VectorXd::Constant(kObs, 0.1 * step);
      agent.observe(obs);
      agent.act(obs, false);
      const Batch<float> batch(8, 300 + static_cast<std::uint64_t>(step));
      agent.update(batch.obs, batch.action, batch.reward, batch.next_obs, batch.terminated);
    }
  };
  Td3<float> straight(kObs, kAct, tiny(11));
  run(straight, 0, 6);

  Td3<float> first(kObs, kAct, tiny(11));
  run(first, 0, 3);
  std::stringstream image;
  image << "prefix";
  save_agent(image, first);
  image << "suffix";

  Td3<float> resumed(kObs, kAct, tiny(11));
  std::string prefix(6, ' ');
  image.read(&prefix[0], 6);
  load_agent(image, resumed);
  std::string suffix;
  image >> suffix;
  EXPECT_EQ(suffix, "suffix");
  expect_same_state(resumed, first);  // the round trip restores every piece
  run(resumed, 3, 6);
  expect_same_state(resumed, straight);

  // A truncated image is refused and leaves the agent unchanged.
  std::stringstream full;
  save_agent(full, first);
  const std::string bytes = full.str();
  testing::expect_load_refused(resumed, bytes.substr(0, bytes.size() / 2));
  expect_same_state(resumed, straight);

  // Another architecture is refused, naming the field, and leaves the agent unchanged; another
  // training setting loads (staged_agent_checkpoint.hpp, is_training_field).
  Td3Config other = tiny(11);
  other.critic.hidden += 8;
  Td3<float> different(kObs, kAct, other);
  testing::expect_load_refused(different, bytes, "critic.hidden");
  Td3Config delayed = tiny(11);
  delayed.policy_delay = 3;
  Td3<float> retrained(kObs, kAct, delayed);
  std::stringstream again(bytes);
  EXPECT_NO_THROW(load_agent(again, retrained));
  EXPECT_EQ(parameter_checksum(retrained), parameter_checksum(first));
}

// The environment concept's sizes and task facts (no dynamics needed here).
struct FakeTask {
  int observation_dim() const { return kObs; }
  int action_dim() const { return kAct; }
  int max_episode_steps() const { return 1000; }
  bool can_terminate() const { return false; }
};

TEST(Td3, BuildsFromAnEnvironmentAndTrainsFromTheReplayBuffer) {
  Td3Config c = tiny();
  c.gamma.reset();
  Td3<float> agent(FakeTask{}, c);
  EXPECT_EQ(*agent.config().gamma, discount_heuristic(1000));
  ReplayBuffer<float> buffer(64, kObs, kAct);
  Rng rng(8);
  for (int k = 0; k < 40; ++k) {
    const Eigen::VectorXd obs = random_matrix(kObs, 1, rng), next = random_matrix(kObs, 1, rng);
    agent.observe(obs);
    buffer.add(obs, agent.act(obs, false), standard_normal(rng), next, k % 10 == 9, false);
  }
  ReplayBuffer<float>::Batch batch;
  for (int k = 0; k < 4; ++k) {
    buffer.sample(16, agent.rng(), batch);
    const auto stats = agent.update(batch);
    EXPECT_TRUE(std::isfinite(stats.critic_loss));
    EXPECT_EQ(stats.actor_updated, k % 2 == 1);
  }
  EXPECT_EQ(agent.updates(), 4);
  EXPECT_EQ(agent.actor_updates(), 2);
}

}  // namespace
}  // namespace td3_test
}  // namespace simba
