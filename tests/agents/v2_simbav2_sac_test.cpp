#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/rl/simbav2_checkpoint.hpp"
#include "simba/rl/simbav2_sac.hpp"
#include "support/trainer_agents.hpp"

namespace simba {
namespace v2_simbav2_sac_test {
namespace {

constexpr Index kObs = 3, kAct = 2, kBatch = 8;

SimbaV2SacConfig tiny_config(int critics) {
  SimbaV2SacConfig c;
  c.actor = {8, 1, 2};
  c.critic = {8, 1, 2};
  c.num_critics = critics;
  c.gamma = 0.9;
  c.lr_decay_updates = 10;
  c.seed = 11;
  return c;
}

template <typename Scalar>
struct Batch {
  Matrix<Scalar> obs, action, reward, next_obs, terminated;
};

template <typename Scalar>
Batch<Scalar> random_batch(std::uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd obs(kObs, kBatch), act(kAct, kBatch), rew(1, kBatch), next(kObs, kBatch);
  fill_standard_normal(obs, rng);
  fill_standard_normal(act, rng);
  fill_standard_normal(rew, rng);
  fill_standard_normal(next, rng);
  Eigen::MatrixXd term = Eigen::MatrixXd::Zero(1, kBatch);
  term(0, 1) = 1.0;
  term(0, 5) = 1.0;
  Batch<Scalar> b;
  b.obs = (2.0 * obs.array() + 1.0).matrix().cast<Scalar>();
  b.action = act.array().tanh().matrix().cast<Scalar>();
  b.reward = (3.0 * rew).cast<Scalar>();
  b.next_obs = (2.0 * next.array() + 1.0).matrix().cast<Scalar>();
  b.terminated = term.cast<Scalar>();
  return b;
}

// Feeds the normalisers as a training loop would before an update.
template <typename Agent>
void feed(Agent& agent, std::uint64_t seed) {
  Rng rng(seed);
  for (int t = 0; t < 5; ++t) {
    Eigen::VectorXd o(kObs);
    fill_standard_normal(o, rng);
    agent.observe(o * 2.0);
    agent.observe_reward(o(0), t == 3 ? 1.0 : 0.0);
  }
}

template <typename Scalar>
std::vector<Vector<Scalar>> all_parameters(const SimbaV2Sac<Scalar>& a) {
  std::vector<Vector<Scalar>> v{a.actor().params().values(), a.temperature().values()};
  for (int i = 0; i < a.num_critics(); ++i) {
    v.push_back(a.critic(i).params().values());
    v.push_back(a.target_critic(i).params().values());
  }
  return v;
}

bool is_weight(const std::string& group) {
  return group.size() > 7 && group.compare(group.size() - 7, 7, ".weight") == 0;
}
template <typename Store>
double max_row_norm_error(const Store& store) {
  double worst = 0;
  for (const auto& g : store.groups())
    if (is_weight(g.name)) {
      const Eigen::MatrixXd w = store.value(store.find(g.name)).template cast<double>();
      worst = std::max(worst, (w.rowwise().norm().array() - 1.0).abs().maxCoeff());
    }
  return worst;
}

// Central differences of `loss` along some coordinates of `values` against `grads`.
template <typename Loss>
double worst_gradient_error(Eigen::VectorXd& values, const Eigen::VectorXd& grads, Loss loss,
                            int coordinates) {
  double worst = 0;
  const Index n = values.size();
  const double floor = 1e-3 * grads.cwiseAbs().maxCoeff();
  for (int k = 0; k < coordinates; ++k) {
    const Index i = (static_cast<Index>(k) * 7919) % n;
    const double saved = values(i), h = 1e-5;
    values(i) = saved + h;
    const double up = loss();
    values(i) = saved - h;
    const double down = loss();
    values(i) = saved;
    const double numeric = (up - down) / (2 * h);
    // Relative, with a floor of 1e-3 of the largest gradient entry: with h = 1e-5, central
    // differences of a loss of order 1 carry about 1e-10 of rounding, which dominates entries
    // near zero.
    worst = std::max(worst, std::abs(numeric - grads(i)) /
                                std::max({std::abs(numeric), std::abs(grads(i)), floor}));
    if (std::getenv("SIMBA_V2_SAC_TEST_VERBOSE"))
      std::printf("%ld %.10g %.10g\n", static_cast<long>(i), numeric, grads(i));
  }
  return worst;
}

TEST(SimbaV2Sac, CriticLossGradientMatchesFiniteDifferences) {
  SimbaV2Sac<double> agent(kObs, kAct, tiny_config(2));
  feed(agent, 1);
  const Batch<double> b = random_batch<double>(2);
  agent.normalize_batch(b.obs, b.next_obs);
  agent.scale_rewards(b.reward);
  Eigen::MatrixXd next_noise(kAct, kBatch);
  Rng rng(5);
  fill_standard_normal(next_noise, rng);
  const Eigen::MatrixXd obs_n = agent.normalized_obs(), next_n = agent.normalized_next_obs(),
                        reward = agent.scaled_reward();
  const auto loss = [&] {
    return agent.critic_loss(obs_n, b.action, reward, next_n, b.terminated, next_noise, false);
  };
  for (int i = 0; i < 2; ++i) agent.critic(i).params().zero_grad();
  const Eigen::VectorXd actor_before = agent.actor().params().grads();
  const double l =
      agent.critic_loss(obs_n, b.action, reward, next_n, b.terminated, next_noise, true);
  EXPECT_EQ(l, loss());
  EXPECT_GT(l, 0.0);
  // The projected target is a distribution per sample.
  for (Index j = 0; j < kBatch; ++j) EXPECT_NEAR(agent.projected_target().col(j).sum(), 1.0, 1e-12);
  for (int i = 0; i < 2; ++i) {
    const Eigen::VectorXd g = agent.critic(i).params().grads();
    EXPECT_GT(g.norm(), 0.0);
    EXPECT_LT(worst_gradient_error(agent.critic(i).params().values(), g, loss, 60), 1e-5)
        << "critic " << i;
  }
  EXPECT_EQ(agent.actor().params().grads(), actor_before);  // the critic loss leaves the actor
}

// The critic's target by hand: a' from the actor at s', per sample the target critic with the
// lower expected Q (ties: the first) gives the probabilities, projected with the atoms
// r~ + gamma (1 - terminated) (z - alpha log pi(a'|s')).
TEST(SimbaV2Sac, TargetComesFromTheTargetCriticWithTheLowerExpectedQ) {
  SimbaV2Sac<double> agent(kObs, kAct, tiny_config(2));
  feed(agent, 1);
  Batch<double> b = random_batch<double>(9);
  agent.normalize_batch(b.obs, b.next_obs);
  agent.scale_rewards(b.reward);
  EXPECT_EQ(agent.scaled_reward(), b.reward / agent.reward_scaler().denominator());
  Eigen::MatrixXd next_noise(kAct, kBatch);
  Rng rng(8);
  fill_standard_normal(next_noise, rng);
  const Eigen::MatrixXd obs_n = agent.normalized_obs(), next_n = agent.normalized_next_obs(),
                        reward = agent.scaled_reward();
  agent.critic_loss(obs_n, b.action, reward, next_n, b.terminated, next_noise, false);

  const TanhGaussianSample<double> next = agent.actor().sample(next_n, next_noise);
  Eigen::MatrixXd x(kObs + kAct, kBatch);
  x << next_n, next.action;
  const Eigen::MatrixXd q0 = agent.target_critic(0).predict_q(x),
                        q1 = agent.target_critic(1).predict_q(x);
  const Eigen::MatrixXd p0 = agent.target_critic(0).predict(x).array().exp(),
                        p1 = agent.target_critic(1).predict(x).array().exp();
  Eigen::MatrixXd chosen(p0.rows(), kBatch);
  int from_second = 0;
  for (Index j = 0; j < kBatch; ++j) {
    const bool second = q1(0, j) < q0(0, j);
    from_second += second ? 1 : 0;
    chosen.col(j) = second ? p1.col(j) : p0.col(j);
  }
  const Eigen::MatrixXd entropy = agent.alpha() * next.log_prob;
  Eigen::MatrixXd expected(p0.rows(), kBatch);
  project_categorical<double>(agent.config().support, chosen, reward, b.terminated, entropy, 0.9,
                              expected);
  EXPECT_LT((agent.projected_target() - expected).cwiseAbs().maxCoeff(), 1e-12)
      << from_second << " of " << kBatch << " samples from the second target";
  // Both targets are chosen for some samples here, and the result is not what the mean of
  // their distributions would give.
  EXPECT_GT(from_second, 0);
  EXPECT_LT(from_second, kBatch);
  const Eigen::MatrixXd mean = 0.5 * (p0 + p1);
  Eigen::MatrixXd from_mean(p0.rows(), kBatch);
  project_categorical<double>(agent.config().support, mean, reward, b.terminated, entropy, 0.9,
                              from_mean);
  EXPECT_GT((agent.projected_target() - from_mean).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SimbaV2Sac, ActorLossGradientMatchesFiniteDifferences) {
  SimbaV2Sac<double> agent(kObs, kAct, tiny_config(2));
  feed(agent, 1);
  const Batch<double> b = random_batch<double>(3);
  agent.normalize_batch(b.obs, b.next_obs);
  const Eigen::MatrixXd obs_n = agent.normalized_obs();
  Eigen::MatrixXd noise(kAct, kBatch);
  Rng rng(6);
  fill_standard_normal(noise, rng);
  const Eigen::VectorXd critic_grads = agent.critic(0).params().grads();
  agent.actor().params().zero_grad();
  agent.actor_loss(obs_n, noise, true);
  const Eigen::VectorXd g = agent.actor().params().grads();
  EXPECT_EQ(agent.critic(0).params().grads(), critic_grads);  // input-only through the critics
  EXPECT_LT(worst_gradient_error(
                agent.actor().params().values(), g,
                [&] { return agent.actor_loss(obs_n, noise, false); }, 60),
            1e-5);
}

// update() is the reference's sequence of stages: actor (pre-update critic and alpha),
// temperature, critics against the updated actor and alpha, targets; bit for bit.
TEST(SimbaV2Sac, UpdateRunsTheReferenceOrder) {
  SimbaV2Sac<double> a(kObs, kAct, tiny_config(2)), b(kObs, kAct, tiny_config(2)),
      c(kObs, kAct, tiny_config(2));
  feed(a, 1);
  feed(b, 1);
  feed(c, 1);
  const Batch<double> batch = random_batch<double>(4);
  const SimbaV2SacUpdateStats stats = a.update(batch);

  b.normalize_batch(batch.obs, batch.next_obs);
  b.scale_rewards(batch.reward);
  Eigen::MatrixXd noise(kAct, kBatch), next_noise(kAct, kBatch);
  fill_standard_normal(noise, b.rng());
  fill_standard_normal(next_noise, b.rng());
  const Eigen::MatrixXd obs_n = b.normalized_obs(), next_n = b.normalized_next_obs(),
                        reward = b.scaled_reward();
  EXPECT_EQ(stats.actor_loss, b.actor_loss(obs_n, noise, false));
  const double alpha0 = b.alpha();
  b.update_actor(obs_n, noise);
  const double entropy = -b.actor().log_prob().mean();
  EXPECT_EQ(stats.entropy, entropy);
  EXPECT_EQ(stats.temperature_loss, alpha0 * (entropy - b.target_entropy()));
  b.update_temperature(entropy);
  EXPECT_EQ(stats.alpha, b.alpha());
  EXPECT_NE(b.alpha(), alpha0);
  // The critic loss of the update is the one with the updated actor and temperature ...
  EXPECT_EQ(stats.critic_loss, b.critic_loss(obs_n, batch.action, reward, next_n, batch.terminated,
                                             next_noise, false));
  // ... not the one before them.
  c.normalize_batch(batch.obs, batch.next_obs);
  c.scale_rewards(batch.reward);
  EXPECT_NE(stats.critic_loss, c.critic_loss(obs_n, batch.action, reward, next_n, batch.terminated,
                                             next_noise, false));
  b.update_critics(obs_n, batch.action, reward, next_n, batch.terminated, next_noise);
  b.update_targets();
  EXPECT_EQ(all_parameters(a), all_parameters(b));
  EXPECT_EQ(a.rng(), b.rng());
  EXPECT_EQ(a.updates(), 1);
}

TEST(SimbaV2Sac, LearningRateDecaysLinearlyFromTheFirstUpdate) {
  SimbaV2SacConfig config = tiny_config(1);
  config.lr_decay_updates = 4;
  EXPECT_EQ(learning_rate(config, 0), 1e-4);
  EXPECT_NEAR(learning_rate(config, 2), 7.5e-5, 1e-19);
  EXPECT_EQ(learning_rate(config, 4), 5e-5);
  EXPECT_EQ(learning_rate(config, 1000), 5e-5);
  EXPECT_EQ(learning_rate(config, -3), 1e-4);
  const SimbaV2SacConfig defaults;
  EXPECT_EQ(learning_rate(defaults, 0), 1e-4);
  EXPECT_NEAR(learning_rate(defaults, 500'000), 7.5e-5, 1e-19);
  EXPECT_EQ(learning_rate(defaults, 1'000'000), 5e-5);
  // Update k steps every optimiser at the rate of count k - 1.
  SimbaV2Sac<float> agent(kObs, kAct, config);
  feed(agent, 1);
  const Batch<float> b = random_batch<float>(4);
  for (int k = 1; k <= 6; ++k) {
    const SimbaV2SacUpdateStats stats = agent.update(b);
    const double expected = learning_rate(config, k - 1);
    EXPECT_EQ(stats.learning_rate, expected) << k;
    EXPECT_EQ(agent.actor_optimizer().lr(), expected) << k;
    EXPECT_EQ(agent.critic_optimizer(0).lr(), expected) << k;
    EXPECT_EQ(agent.temperature_optimizer().lr(), expected) << k;
    EXPECT_EQ(agent.actor_optimizer().step_count(), k);
    EXPECT_EQ(agent.actor_optimizer().config().weight_decay, 0.0);
  }
}

TEST(SimbaV2Sac, ProjectsTheOnlineNetworksNotTheTargets) {
  SimbaV2SacConfig config = tiny_config(2);
  config.lr_init = config.lr_end = 3e-2;  // large steps, so an unprojected row shows
  SimbaV2Sac<double> agent(kObs, kAct, config);
  feed(agent, 1);
  const Batch<double> b = random_batch<double>(4);
  for (int k = 0; k < 3; ++k) {
    std::vector<Eigen::VectorXd> before;
    for (int i = 0; i < 2; ++i) before.push_back(agent.target_critic(i).params().values());
    agent.update(b);
    EXPECT_LT(max_row_norm_error(agent.actor().params()), 1e-12);
    for (int i = 0; i < 2; ++i) {
      EXPECT_LT(max_row_norm_error(agent.critic(i).params()), 1e-12);
      const Eigen::VectorXd polyak =
          (1 - config.tau) * before[static_cast<std::size_t>(i)].array() +
          config.tau * agent.critic(i).params().values().array();
      EXPECT_LT((agent.target_critic(i).params().values() - polyak).cwiseAbs().maxCoeff(), 1e-15);
    }
  }
  for (int i = 0; i < 2; ++i) EXPECT_GT(max_row_norm_error(agent.target_critic(i).params()), 1e-9);
}

TEST(SimbaV2Sac, TwoCriticsOnlyWhereTheTaskCanTerminate) {
  SimbaV2SacConfig config = tiny_config(1);
  config.num_critics.reset();
  config.gamma.reset();
  const SimbaV2Sac<float> never(TaskSpec{kObs, kAct, 1000, false}, config);
  EXPECT_EQ(never.num_critics(), 1);
  EXPECT_EQ(*never.config().gamma, discount_heuristic(1000));
  SimbaV2Sac<float> episodic(TaskSpec{kObs, kAct, 1000, true}, config);
  EXPECT_EQ(episodic.num_critics(), 2);
  EXPECT_THROW(SimbaV2Sac<float>(kObs, kAct, config), std::invalid_argument);
  feed(episodic, 1);
  const SimbaV2SacUpdateStats s = episodic.update(random_batch<float>(4));
  EXPECT_TRUE(std::isfinite(s.critic_loss) && std::isfinite(s.actor_loss));
}

TEST(SimbaV2Sac, CheckpointResumesBitExactly) {
  const SimbaV2SacConfig config = tiny_config(2);
  SimbaV2Sac<float> a(kObs, kAct, config), uninterrupted(kObs, kAct, config);
  std::vector<Batch<float>> batches;
  for (std::uint64_t s = 0; s < 6; ++s) batches.push_back(random_batch<float>(100 + s));
  const auto step = [&](SimbaV2Sac<float>& agent, int k) {
    feed(agent, 50 + static_cast<std::uint64_t>(k));
    agent.act(Eigen::VectorXd::Constant(kObs, 0.3), false);
    agent.update(batches[static_cast<std::size_t>(k)]);
  };
  for (int k = 0; k < 3; ++k) {
    step(a, k);
    step(uninterrupted, k);
  }
  std::stringstream image;
  save_agent(image, a);
  SimbaV2Sac<float> resumed(kObs, kAct, config);
  load_agent(image, resumed);
  EXPECT_EQ(all_parameters(resumed), all_parameters(a));
  EXPECT_EQ(resumed.rng(), a.rng());
  EXPECT_EQ(resumed.updates(), 3);
  EXPECT_EQ(resumed.actor_optimizer().step_count(), 3);
  EXPECT_EQ(resumed.rsnorm().mean(), a.rsnorm().mean());
  EXPECT_EQ(resumed.rsnorm().count(), a.rsnorm().count());
  EXPECT_EQ(resumed.reward_scaler().statistics().var, a.reward_scaler().statistics().var);
  EXPECT_EQ(resumed.reward_scaler().statistics().G, a.reward_scaler().statistics().G);
  for (int k = 3; k < 6; ++k) {
    step(resumed, k);
    step(uninterrupted, k);
  }
  EXPECT_EQ(all_parameters(resumed), all_parameters(uninterrupted));
  EXPECT_EQ(resumed.actor_optimizer().lr(), uninterrupted.actor_optimizer().lr());
  EXPECT_EQ(resumed.rng(), uninterrupted.rng());
  EXPECT_EQ(resumed.act(Eigen::VectorXd::Constant(kObs, 0.1), false),
            uninterrupted.act(Eigen::VectorXd::Constant(kObs, 0.1), false));
  // The same through a file.
  const std::string path = ::testing::TempDir() + "simbav2_sac_test_agent.ckpt";
  save_agent(path, resumed);
  SimbaV2Sac<float> from_file(kObs, kAct, config);
  load_agent(path, from_file);
  EXPECT_EQ(all_parameters(from_file), all_parameters(resumed));
  EXPECT_EQ(from_file.rng(), resumed.rng());
  std::remove(path.c_str());
}

TEST(SimbaV2Sac, RefusedCheckpointLeavesTheAgentUnchanged) {
  SimbaV2Sac<float> a(kObs, kAct, tiny_config(2));
  feed(a, 1);
  a.update(random_batch<float>(4));
  std::string bytes;
  {
    std::stringstream s;
    save_agent(s, a);
    bytes = s.str();
  }
  SimbaV2SacConfig other = tiny_config(2);
  other.gamma = 0.8;
  SimbaV2Sac<float> different(kObs, kAct, other);
  testing::expect_load_refused(different, bytes, "gamma");
  SimbaV2Sac<float> one(kObs, kAct, tiny_config(1));
  testing::expect_load_refused(one, bytes);
  bytes[bytes.size() - 40] = static_cast<char>(bytes[bytes.size() - 40] ^ 0x11);
  SimbaV2Sac<float> fresh(kObs, kAct, tiny_config(2));
  testing::expect_load_refused(fresh, bytes);
  EXPECT_EQ(fresh.updates(), 0);
}

TEST(SimbaV2Sac, RejectsBadInputAndStaysUnchanged) {
  SimbaV2Sac<float> agent(kObs, kAct, tiny_config(2));
  feed(agent, 1);
  const auto params = all_parameters(agent);
  const Rng rng = agent.rng();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  // Shape errors throw std::invalid_argument, non-finite or out-of-range values std::domain_error
  // (as Sac and Td3).
  const auto expect_message = [&](Batch<float> b, const std::string& fragment,
                                  bool shape_error = false) {
    try {
      agent.update(b);
      ADD_FAILURE() << "no throw, expected " << fragment;
    } catch (const std::domain_error& e) {
      EXPECT_FALSE(shape_error) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    } catch (const std::invalid_argument& e) {
      EXPECT_TRUE(shape_error) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  Batch<float> b = random_batch<float>(4);
  b.obs(1, 2) = nan;
  expect_message(b, "SimbaV2Sac::update: obs(1, 2) is not finite");
  b = random_batch<float>(4);
  b.reward(0, 6) = inf;
  expect_message(b, "reward(0, 6) is not finite");
  b = random_batch<float>(4);
  b.next_obs(0, 0) = -inf;
  expect_message(b, "next_obs(0, 0) is not finite");
  b = random_batch<float>(4);
  b.terminated(0, 3) = 2;
  expect_message(b, "terminated(0, 3) = 2");
  b = random_batch<float>(4);
  b.action = Matrix<float>::Zero(kAct + 1, kBatch);
  expect_message(b, "action has shape", true);
  b = random_batch<float>(4);
  b.reward = Matrix<float>::Zero(1, kBatch - 1);
  expect_message(b, "reward has shape", true);
  EXPECT_EQ(all_parameters(agent), params);
  EXPECT_EQ(agent.rng(), rng);
  EXPECT_EQ(agent.updates(), 0);
  // One exception policy across the agents: shapes std::invalid_argument, values
  // std::domain_error (as Sac, Td3 and Ppo).
  EXPECT_THROW(agent.act(Eigen::VectorXd::Constant(kObs, std::nan("")), false), std::domain_error);
  EXPECT_THROW(agent.act(Eigen::VectorXd::Zero(kObs + 1), true), std::invalid_argument);
  EXPECT_THROW(agent.observe_reward(std::nan(""), 0.0), std::invalid_argument);
  const double count = agent.rsnorm().count();
  Eigen::VectorXd bad_obs = Eigen::VectorXd::Zero(kObs);
  bad_obs(2) = std::numeric_limits<double>::infinity();
  try {
    agent.observe(bad_obs);
    ADD_FAILURE() << "observe took an infinite value";
  } catch (const std::domain_error& e) {
    EXPECT_NE(
        std::string(e.what()).find("SimbaV2Sac::observe: the observation is not finite: entry 2"),
        std::string::npos)
        << e.what();
  }
  EXPECT_EQ(agent.rsnorm().count(), count);
  EXPECT_EQ(agent.rng(), rng);
  SimbaV2SacConfig bad = tiny_config(3);
  EXPECT_THROW(SimbaV2Sac<float>(kObs, kAct, bad), std::invalid_argument);
  bad = tiny_config(2);
  bad.lr_decay_updates = 0;
  EXPECT_THROW(SimbaV2Sac<float>(kObs, kAct, bad), std::invalid_argument);
}

// Issue 23 item 8: the trainer folds the step's reward into the scaler after the step's updates;
// check_reward() lets it refuse an overflowing reward before it commits the step. It throws what
// observe_reward() would and changes nothing.
TEST(SimbaV2Sac, CheckRewardRefusesWhatObserveRewardWouldAndChangesNothing) {
  SimbaV2Sac<float> agent(kObs, kAct, tiny_config(2));
  feed(agent, 1);
  const RewardScalerStatistics before = agent.reward_scaler().statistics();
  EXPECT_THROW(agent.check_reward(1e200, 0.0), std::invalid_argument);
  EXPECT_THROW(agent.check_reward(std::nan(""), 0.0), std::invalid_argument);
  EXPECT_THROW(agent.observe_reward(1e200, 0.0), std::invalid_argument);
  EXPECT_EQ(agent.reward_scaler().statistics().G, before.G);
  EXPECT_EQ(agent.reward_scaler().statistics().count, before.count);
  agent.check_reward(1.0, 0.0);
  EXPECT_EQ(agent.reward_scaler().statistics().count, before.count);
}

// Issue 23 item 3: a temperature beyond the agent's scalar (initial_temperature 1e300 is a valid
// configuration, and a crafted checkpoint can hold such a log_alpha) made every target atom NaN,
// which the projection cast to an index. update() refuses it before anything changes.
TEST(SimbaV2Sac, RefusesATemperatureBeyondTheScalarAndStaysUnchanged) {
  SimbaV2SacConfig c = tiny_config(2);
  c.initial_temperature = 1e300;  // finite in double, infinite in float
  SimbaV2Sac<float> agent(kObs, kAct, c);
  feed(agent, 1);
  const auto params = all_parameters(agent);
  const Rng rng = agent.rng();
  try {
    agent.update(random_batch<float>(4));
    ADD_FAILURE() << "an infinite temperature was used";
  } catch (const std::domain_error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m, "SimbaV2Sac::update: the temperature alpha = exp(log_alpha = 690.776) = " +
                     number_string(agent.alpha()) +
                     " is not finite in the agent's scalar, so the actor loss and the target's "
                     "entropy term would not be; the agent is unchanged");
  }
  EXPECT_EQ(all_parameters(agent), params);
  EXPECT_EQ(agent.rng(), rng);
  EXPECT_EQ(agent.updates(), 0);
  EXPECT_EQ(agent.actor_optimizer().step_count(), 0);
  EXPECT_EQ(agent.temperature_optimizer().step_count(), 0);
}

// Issue 23 item 3: a finite reward that the reward scaler's denominator (small after constant
// rewards) carries beyond float is refused before anything changes, naming the sample.
TEST(SimbaV2Sac, RefusesARewardThatOverflowsWhenScaledAndStaysUnchanged) {
  SimbaV2Sac<float> agent(kObs, kAct, tiny_config(2));
  for (int t = 0; t < 10; ++t) {
    agent.observe(Eigen::VectorXd::Ones(kObs) * t);
    agent.observe_reward(0.0, 0.0);  // the return's variance shrinks towards 0
  }
  const auto params = all_parameters(agent);
  const Rng rng = agent.rng();
  Batch<float> b = random_batch<float>(4);
  b.reward(0, 2) = 3e38f;
  try {
    agent.update(b);
    ADD_FAILURE() << "a scaled reward of inf was used";
  } catch (const std::domain_error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("SimbaV2Sac::update: reward(0, 2) = 3e+38 divided by the reward scaler's "
                      "denominator ",
                      0),
              0)
        << m;
    EXPECT_NE(m.find(" is not finite in the agent's scalar; the agent is unchanged"),
              std::string::npos)
        << m;
  }
  EXPECT_EQ(all_parameters(agent), params);
  EXPECT_EQ(agent.rng(), rng);
  EXPECT_EQ(agent.updates(), 0);
}

// Issue 23 item 3: a target that becomes non-finite inside the update (here an entropy term
// alpha * log pi(a'|s') beyond float: alpha is finite, about 3.3e38, but its product with the
// log-probability is not) is refused before the projection. The actor and temperature steps of
// that update have been applied; the error says so, and the critics, their targets and the update
// count are unchanged.
TEST(SimbaV2Sac, ATargetThatOverflowsInsideTheUpdateSaysWhatWasApplied) {
  SimbaV2Sac<float> agent(kObs, kAct, tiny_config(2));
  feed(agent, 1);
  agent.temperature().values()(0) = 88.7f;  // exp(88.7) = 3.3e38 < FLT_MAX
  std::vector<Vector<float>> critics;
  for (int i = 0; i < agent.num_critics(); ++i) {
    critics.push_back(agent.critic(i).params().values());
    critics.push_back(agent.target_critic(i).params().values());
  }
  try {
    agent.update(random_batch<float>(4));
    ADD_FAILURE() << "the overflowing target was projected";
  } catch (const std::domain_error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("SimbaV2Sac::update: this update's actor and temperature steps were applied "
                      "(committed); its critic and target steps were not and updates() is "
                      "unchanged: SimbaV2Sac::critic_loss: the target's entropy term ",
                      0),
              0)
        << m;
    EXPECT_NE(m.find("; nothing was projected"), std::string::npos) << m;
    if (std::getenv("SIMBA_V2_SAC_TEST_VERBOSE")) std::printf("%s\n", m.c_str());
  }
  std::vector<Vector<float>> after;
  for (int i = 0; i < agent.num_critics(); ++i) {
    after.push_back(agent.critic(i).params().values());
    after.push_back(agent.target_critic(i).params().values());
  }
  EXPECT_EQ(after, critics);
  EXPECT_EQ(agent.updates(), 0);
  EXPECT_EQ(agent.actor_optimizer().step_count(), 1);
  EXPECT_EQ(agent.critic_optimizer(0).step_count(), 0);
}

// Issue 23 item 3: lr_init 1e4 is a valid configuration that drives the temperature beyond any
// scalar within an update or two. Whatever happens first is a std::domain_error from update()
// naming its cause, never an abort, an out-of-bounds write or a silent NaN target.
TEST(SimbaV2Sac, AHugeLearningRateEndsInAPreciseErrorNotANaNTarget) {
  SimbaV2SacConfig c = tiny_config(2);
  c.lr_init = c.lr_end = 1e4;
  SimbaV2Sac<float> agent(kObs, kAct, c);
  feed(agent, 1);
  for (int k = 0; k < 30; ++k) {
    try {
      agent.update(random_batch<float>(static_cast<std::uint64_t>(k)));
    } catch (const std::domain_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("SimbaV2Sac::update: ", 0), 0) << e.what();
      if (std::getenv("SIMBA_V2_SAC_TEST_VERBOSE")) std::printf("update %d: %s\n", k, e.what());
      return;
    }
    ASSERT_TRUE(agent.projected_target().allFinite()) << "update " << k;
  }
}

// act() into the caller's vector (issue 11): the returning call's bits and draws, which are the
// actor's predict path on the RSNorm-normalised observation with act_dim draws from the engine,
// as before acting went through infer(); updates in between (other batch sizes in the networks'
// training buffers) change nothing in the acting buffers' results.
TEST(SimbaV2Sac, ActIntoTheCallersVectorIsTheReturningCallBitForBit) {
  const SimbaV2SacConfig config = tiny_config(2);
  SimbaV2Sac<float> a(kObs, kAct, config), b(kObs, kAct, config);
  feed(a, 3);
  feed(b, 3);
  Eigen::VectorXd out(kAct);
  for (std::uint64_t k = 0; k < 3; ++k) {
    Eigen::VectorXd obs(kObs);
    Rng obs_rng(20 + k);
    fill_standard_normal(obs, obs_rng);
    const Matrix<float> normalized = a.rsnorm().predict(obs).cast<float>();
    for (const bool deterministic : {true, false, false}) {
      Rng engine = a.rng();
      Matrix<float> noise(kAct, 1);
      fill_standard_normal(noise, engine);
      const Eigen::VectorXd expected =
          deterministic ? a.actor().deterministic(normalized).col(0).cast<double>().eval()
                        : a.actor().sample(normalized, noise).action.col(0).cast<double>().eval();
      const Eigen::VectorXd returned = a.act(obs, deterministic);
      b.act(obs, deterministic, out);
      EXPECT_EQ(returned, expected) << k << deterministic;
      EXPECT_EQ(out, returned) << k << deterministic;
      if (!deterministic) {
        EXPECT_EQ(a.rng(), engine);
      }
    }
    a.update(random_batch<float>(30 + k));
    b.update(random_batch<float>(30 + k));
  }
  EXPECT_EQ(a.rng(), b.rng());
  EXPECT_EQ(all_parameters(a), all_parameters(b));
}

// The overload's checks: shapes std::invalid_argument (the action left as it was), a NaN
// observation std::domain_error, an observation so large that the actor overflows float
// std::domain_error; the engine unchanged by every refusal.
// act_batch (as Sac's): the draws of N single calls in order, the engine left where they leave
// it, the single call's bits for one column and its values to rounding for more; the RSNorm
// statistics unchanged; the same checks as act().
TEST(SimbaV2Sac, ActBatchIsNSingleCallsAtOnce) {
  for (const bool deterministic : {true, false}) {
    SimbaV2Sac<double> agent(kObs, kAct, tiny_config(1));
    feed(agent, 4);
    const double count = agent.rsnorm().count();
    Rng rng(5);
    for (const Index n : {1, 3, 8}) {
      Eigen::MatrixXd obs(kObs, n);
      for (Index j = 0; j < n; ++j)
        for (Index i = 0; i < kObs; ++i) obs(i, j) = uniform(rng, -1.0, 1.0);
      const Rng start = agent.rng();
      const Eigen::MatrixXd batch = agent.act_batch(obs, deterministic);
      ASSERT_EQ(batch.rows(), kAct);
      ASSERT_EQ(batch.cols(), n);
      const Rng after = agent.rng();
      agent.rng() = start;
      Eigen::MatrixXd single(kAct, n);
      for (Index j = 0; j < n; ++j) single.col(j) = agent.act(obs.col(j), deterministic);
      EXPECT_EQ(agent.rng(), after) << n;
      if (n == 1) {
        EXPECT_EQ(batch, single);
      } else {
        EXPECT_LE((batch - single).cwiseAbs().maxCoeff(), 1e-12) << n;
      }
    }
    EXPECT_EQ(agent.rsnorm().count(), count);
    EXPECT_THROW(agent.act_batch(Eigen::MatrixXd::Zero(kObs + 1, 2), true), std::invalid_argument);
    EXPECT_THROW(agent.act_batch(Eigen::MatrixXd::Zero(kObs, 0), true), std::invalid_argument);
    Eigen::MatrixXd bad = Eigen::MatrixXd::Zero(kObs, 2);
    bad(0, 1) = std::nan("");
    const Rng before = agent.rng();
    EXPECT_THROW(agent.act_batch(bad, deterministic), std::domain_error);
    EXPECT_EQ(agent.rng(), before);
  }
}

TEST(SimbaV2Sac, ActIntoRefusesBadArgumentsAndChangesNothing) {
  SimbaV2Sac<float> agent(kObs, kAct, tiny_config(1));
  feed(agent, 4);
  const Rng before = agent.rng();
  Eigen::VectorXd wrong = Eigen::VectorXd::Constant(kAct + 1, 5.0);
  const Eigen::VectorXd obs = Eigen::VectorXd::Constant(kObs, 0.2);
  EXPECT_THROW(agent.act(obs, false, wrong), std::invalid_argument);
  EXPECT_TRUE((wrong.array() == 5.0).all());
  Eigen::VectorXd out = Eigen::VectorXd::Constant(kAct, 5.0);
  EXPECT_THROW(agent.act(Eigen::VectorXd::Zero(kObs + 1), false, out), std::invalid_argument);
  Eigen::VectorXd nan_obs = obs;
  nan_obs(1) = std::nan("");
  EXPECT_THROW(agent.act(nan_obs, false, out), std::domain_error);
  Eigen::VectorXd huge = obs;
  huge(0) = 1e300;
  for (const bool deterministic : {true, false}) {
    EXPECT_THROW(agent.act(huge, deterministic, out), std::domain_error) << deterministic;
    EXPECT_THROW(agent.act(huge, deterministic), std::domain_error) << deterministic;
  }
  EXPECT_TRUE((out.array() == 5.0).all());
  EXPECT_EQ(agent.rng(), before);
  agent.act(obs, false, out);
  EXPECT_TRUE(out.allFinite());
  EXPECT_TRUE((out.array().abs() <= 1.0).all());
}

}  // namespace
}  // namespace v2_simbav2_sac_test
}  // namespace simba
