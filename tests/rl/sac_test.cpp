#include "simba/rl/sac.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cfenv>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/rl/envs/mountain_car_continuous.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every non-template member compiles for both scalar types.
template class simba::Sac<float>;
template class simba::Sac<double>;

namespace simba {
namespace sac_test {
namespace {

using Agent = Sac<double>;
using Mat = Eigen::MatrixXd;
using testing::random_matrix;

constexpr Index kObs = 3;
constexpr Index kAct = 2;
constexpr double kFdBound = 1e-6;     // worst relative error of a central-difference check
constexpr double kKinkMargin = 1e-3;  // 100 times the checker's step of 1e-5
constexpr double kTieMargin = 1e-2;   // between the two critics' Q at every sample

// Tiny networks, one block each; learning rates large enough that a few updates move every
// parameter (biases, LayerNorm scales) away from its initial value.
SacConfig tiny_config(int num_critics, std::uint64_t seed = 7, const std::string& arch = "simba") {
  SacConfig c;
  c.actor = {arch, 8, 1};
  c.critic = {arch, 12, 1};
  c.num_critics = num_critics;
  c.actor_lr = 3e-3;
  c.critic_lr = 3e-3;
  c.temperature_lr = 3e-3;
  c.initial_temperature = 0.2;  // large enough that the log-prob terms matter
  c.gamma = 0.9;
  c.tau = 0.05;
  c.seed = seed;
  return c;
}

struct Batch {
  Mat obs, action, reward, next_obs, terminated;
};

// Raw transitions whose observations are far from RSNorm's prior (mean 0, var 1).
Batch random_batch(Rng& rng, Index b) {
  Batch t;
  t.obs = (2.0 * random_matrix(kObs, b, rng).array() + 1.5).matrix();
  t.action.resize(kAct, b);
  fill_uniform(t.action, rng, -1.0, 1.0);
  t.reward = random_matrix(1, b, rng);
  t.next_obs = t.obs + 0.3 * random_matrix(kObs, b, rng);
  t.terminated.resize(1, b);
  for (Index j = 0; j < b; ++j) t.terminated(0, j) = uniform01(rng) < 0.4 ? 1.0 : 0.0;
  return t;
}

// Moves statistics, parameters and temperature away from their initial values.
void warm_up(Agent& agent, Rng& rng, int updates = 3) {
  for (int i = 0; i < 20; ++i) agent.observe(random_batch(rng, 1).obs.col(0));
  for (int i = 0; i < updates; ++i) agent.update(random_batch(rng, 6));
}

::testing::AssertionResult same_bits(const Mat& a, const Mat& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    return ::testing::AssertionFailure()
           << "shapes " << a.rows() << "x" << a.cols() << " and " << b.rows() << "x" << b.cols();
  if ((a.array() == b.array()).all()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "max |difference| " << (a - b).cwiseAbs().maxCoeff() << " over " << a.size();
}

Mat concat(const Mat& top, const Mat& bottom) {
  Mat m(top.rows() + bottom.rows(), top.cols());
  m << top, bottom;
  return m;
}

// --- An independent reference forward of the encoders, read from the parameter stores by group
// name. It gives the smallest |pre-activation| of any ReLU, so finite differences can be placed
// where no step crosses a kink; its outputs are compared with the library's predict().

Mat param(const ParameterStore<double>& s, const std::string& name) {
  return s.value(s.find(name));
}

bool has_group(const ParameterStore<double>& s, const std::string& name) {
  return std::any_of(s.groups().begin(), s.groups().end(),
                     [&](const ParameterGroup& g) { return g.name == name; });
}

Mat affine(const ParameterStore<double>& s, const std::string& name, const Mat& x) {
  Mat y = param(s, name + ".weight") * x;
  y.colwise() += param(s, name + ".bias").col(0);
  return y;
}

Mat layer_norm(const ParameterStore<double>& s, const std::string& name, const Mat& x) {
  Mat y(x.rows(), x.cols());
  for (Index j = 0; j < x.cols(); ++j) {
    const double mean = x.col(j).mean();
    const double var = (x.col(j).array() - mean).square().mean();
    y.col(j) = (x.col(j).array() - mean) / std::sqrt(var + 1e-6);
  }
  return (y.array().colwise() * param(s, name + ".scale").col(0).array()).colwise() +
         param(s, name + ".bias").col(0).array();
}

struct Trace {
  Mat out;
  double relu_margin = std::numeric_limits<double>::infinity();
};

// SimBa (embed, pre-LN residual blocks, final LayerNorm) or MLP (Linear+ReLU layers).
Trace encoder_trace(const ParameterStore<double>& s, const std::string& p, const Mat& x) {
  Trace t;
  if (has_group(s, p + ".embed.weight")) {
    Mat h = affine(s, p + ".embed", x);
    for (int b = 0; has_group(s, p + ".block" + std::to_string(b) + ".fc1.weight"); ++b) {
      const std::string q = p + ".block" + std::to_string(b);
      const Mat pre = affine(s, q + ".fc1", layer_norm(s, q + ".ln", h));
      t.relu_margin = std::min(t.relu_margin, pre.cwiseAbs().minCoeff());
      h += affine(s, q + ".fc2", pre.cwiseMax(0.0));
    }
    t.out = layer_norm(s, p + ".ln", h);
    return t;
  }
  Mat h = x;
  for (int l = 0; has_group(s, p + ".fc" + std::to_string(l) + ".weight"); ++l) {
    const Mat pre = affine(s, p + ".fc" + std::to_string(l), h);
    t.relu_margin = std::min(t.relu_margin, pre.cwiseAbs().minCoeff());
    h = pre.cwiseMax(0.0);
  }
  t.out = h;
  return t;
}

Trace critic_trace(const Critic<double>& c, const Mat& obs_action) {
  Trace t = encoder_trace(c.params(), "critic.encoder", obs_action);
  t.out = affine(c.params(), "critic.head", t.out);
  EXPECT_LE((t.out - c.predict(obs_action)).cwiseAbs().maxCoeff(), 1e-12)
      << "the reference forward disagrees with Critic::predict";
  return t;
}

double actor_relu_margin(const Actor<double>& a, const Mat& obs_n) {
  const Trace t = encoder_trace(a.params(), "actor.encoder", obs_n);
  const Mat reference = affine(a.params(), "actor.head.mean", t.out).array().tanh().matrix();
  EXPECT_LE((reference - a.deterministic(obs_n)).cwiseAbs().maxCoeff(), 1e-12)
      << "the reference forward disagrees with Actor::deterministic";
  return t.relu_margin;
}

// Row-wise minimum over the critics' Q (or target Qs) at obs_action, through predict().
Mat min_q(const Agent& agent, const Mat& obs_action, bool targets) {
  Mat q = (targets ? agent.target_critic(0) : agent.critic(0)).predict(obs_action);
  for (int i = 1; i < agent.num_critics(); ++i)
    q = q.cwiseMin((targets ? agent.target_critic(i) : agent.critic(i)).predict(obs_action));
  return q;
}

// a' and log pi(a'|s') of the agent's actor at next_n with the given noise.
void next_action(Agent& agent, const Mat& next_n, const Mat& noise, Mat& action, Mat& log_prob) {
  action = agent.actor().forward(next_n, noise);
  log_prob = agent.actor().log_prob();
}

// y = r + gamma (1 - terminated) (min_i Q_targ_i(s', a') - alpha log pi(a'|s')).
Mat expected_target(Agent& agent, const Mat& reward, const Mat& next_n, const Mat& terminated,
                    const Mat& next_noise) {
  Mat a, log_prob;
  next_action(agent, next_n, next_noise, a, log_prob);
  const Mat soft_q = min_q(agent, concat(next_n, a), true) - agent.alpha() * log_prob;
  return (reward.array() + *agent.config().gamma * (1.0 - terminated.array()) * soft_q.array())
      .matrix();
}

std::vector<ParameterStore<double>*> all_stores(Agent& agent) {
  std::vector<ParameterStore<double>*> s{&agent.actor().params(), &agent.temperature()};
  for (int i = 0; i < agent.num_critics(); ++i) {
    s.push_back(&agent.critic(i).params());
    s.push_back(&agent.target_critic(i).params());
  }
  return s;
}

// Random gradients in every store, so "untouched" can be checked bit for bit.
void fill_random_grads(Agent& agent, Rng& rng) {
  for (auto* s : all_stores(agent)) fill_standard_normal(s->grads(), rng);
}

std::vector<Eigen::VectorXd> grads_of(Agent& agent) {
  std::vector<Eigen::VectorXd> g;
  for (auto* s : all_stores(agent)) g.push_back(s->grads());
  return g;
}

// Every parameter of the agent in one vector: actor, critics, targets, log_alpha.
Eigen::VectorXd all_values(Agent& agent) {
  std::vector<ParameterStore<double>*> s = all_stores(agent);
  Index n = 0;
  for (auto* p : s) n += p->size();
  Eigen::VectorXd v(n);
  Index k = 0;
  for (auto* p : s) {
    v.segment(k, p->size()) = p->values();
    k += p->size();
  }
  return v;
}

// The central-difference check of a scalar loss with respect to every value in `store`:
// loss() evaluates the loss without gradients, accumulate() adds its gradient into the store.
template <typename Loss, typename Accumulate>
testing::GradientCheckReport check_loss(Loss&& loss, Accumulate&& accumulate,
                                        ParameterStore<double>& store) {
  const Mat none(0, 0);
  const Mat one = Mat::Ones(1, 1);
  return testing::check_gradients([&](const Mat&) -> Mat { return Mat::Constant(1, 1, loss()); },
                                  [&](const Mat&) -> Mat {
                                    accumulate();
                                    return none;
                                  },
                                  none, one, &store);
}

// --- 1. Finite differences.

struct ActorPoint {
  Mat obs_n, noise;
};

// Draws normalised observations and noise until no ReLU of the actor or of a critic (at the
// sampled action) is within kKinkMargin of its kink and, with two critics, the critics' Q differ
// by more than kTieMargin at every sample and each critic is the minimum at some sample.
ActorPoint actor_point(const Agent& agent, Rng& rng, Index batch) {
  for (int attempt = 0; attempt < 200; ++attempt) {
    ActorPoint p{random_matrix(kObs, batch, rng), random_matrix(kAct, batch, rng)};
    if (actor_relu_margin(agent.actor(), p.obs_n) < kKinkMargin) continue;
    const Mat in = concat(p.obs_n, agent.actor().sample(p.obs_n, p.noise));
    bool ok = true;
    Mat q(agent.num_critics(), batch);
    for (int i = 0; i < agent.num_critics(); ++i) {
      const Trace t = critic_trace(agent.critic(i), in);
      ok = ok && t.relu_margin >= kKinkMargin;
      q.row(i) = t.out;
    }
    if (agent.num_critics() == 2) {
      ok = ok && (q.row(0) - q.row(1)).cwiseAbs().minCoeff() > kTieMargin;
      ok = ok && (q.row(0).array() < q.row(1).array()).any() &&
           (q.row(1).array() < q.row(0).array()).any();
    }
    if (ok) return p;
  }
  ADD_FAILURE() << "no input away from every ReLU kink and critic tie";
  return {};
}

void check_actor_loss(int num_critics, const std::string& arch) {
  Agent agent(kObs, kAct, tiny_config(num_critics, 7, arch));
  Rng rng(101);
  warm_up(agent, rng);
  const ActorPoint p = actor_point(agent, rng, 6);
  ASSERT_FALSE(::testing::Test::HasFailure());

  // The value: mean(alpha log pi(a~|s) - min_i Q_i(s, a~)), through the public predict().
  Mat a, log_prob;
  next_action(agent, p.obs_n, p.noise, a, log_prob);
  const double expected =
      (agent.alpha() * log_prob - min_q(agent, concat(p.obs_n, a), false)).mean();
  EXPECT_NEAR(agent.actor_loss(p.obs_n, p.noise, false), expected, 1e-12);

  fill_random_grads(agent, rng);
  const std::vector<Eigen::VectorXd> before = grads_of(agent);
  const auto report =
      check_loss([&] { return agent.actor_loss(p.obs_n, p.noise, false); },
                 [&] { agent.actor_loss(p.obs_n, p.noise, true); }, agent.actor().params());
  EXPECT_LE(report.param_error, kFdBound) << report.describe();
  EXPECT_EQ(report.params_checked, agent.actor().params().size());
  // The actor's loss flows through the critics into the action only: every other store's
  // gradients are left bit for bit (index 0 is the actor's, which the check rewrote).
  const std::vector<Eigen::VectorXd> after = grads_of(agent);
  for (std::size_t k = 1; k < after.size(); ++k)
    EXPECT_TRUE(same_bits(after[k], before[k])) << "store " << k;

  // From zero, the critics' gradients stay exactly zero while the actor's become non-zero.
  for (auto* s : all_stores(agent)) s->zero_grad();
  agent.actor_loss(p.obs_n, p.noise, true);
  EXPECT_GT(agent.actor().params().grads().cwiseAbs().maxCoeff(), 0.0);
  for (int i = 0; i < num_critics; ++i) {
    EXPECT_TRUE((agent.critic(i).params().grads().array() == 0.0).all()) << "critic " << i;
    EXPECT_TRUE((agent.target_critic(i).params().grads().array() == 0.0).all()) << "target " << i;
  }
}

TEST(SacGradients, ActorLossOneCritic) { check_actor_loss(1, "simba"); }
TEST(SacGradients, ActorLossMinOverTwoCritics) { check_actor_loss(2, "simba"); }
TEST(SacGradients, ActorLossMlpEncoders) { check_actor_loss(2, "mlp"); }

void check_critic_loss(int num_critics, const std::string& arch) {
  Agent agent(kObs, kAct, tiny_config(num_critics, 9, arch));
  Rng rng(202);
  warm_up(agent, rng);
  // Make the targets differ from the critics (they start equal), so using the wrong networks
  // for y would show.
  for (int i = 0; i < num_critics; ++i)
    agent.target_critic(i).params().values() +=
        0.05 * random_matrix(agent.target_critic(i).params().size(), 1, rng);

  const Index batch = 7;
  Batch b;
  Mat obs_n, next_n, next_noise;
  for (int attempt = 0;; ++attempt) {
    ASSERT_LT(attempt, 200) << "no input away from every ReLU kink";
    b = random_batch(rng, batch);
    obs_n = random_matrix(kObs, batch, rng);
    next_n = random_matrix(kObs, batch, rng);
    next_noise = random_matrix(kAct, batch, rng);
    bool ok = true;
    for (int i = 0; i < num_critics; ++i)
      ok = ok && critic_trace(agent.critic(i), concat(obs_n, b.action)).relu_margin >= kKinkMargin;
    if (ok) break;
  }
  ASSERT_GT(b.terminated.sum(), 0.0);
  ASSERT_LT(b.terminated.sum(), static_cast<double>(batch));

  const auto loss = [&] {
    return agent.critic_loss(obs_n, b.action, b.reward, next_n, b.terminated, next_noise, false);
  };
  // The value: sum_i mean((Q_i(s, a) - y)^2), through the public predict().
  const Mat y = expected_target(agent, b.reward, next_n, b.terminated, next_noise);
  double expected = 0;
  for (int i = 0; i < num_critics; ++i)
    expected += (agent.critic(i).predict(concat(obs_n, b.action)) - y).squaredNorm() /
                static_cast<double>(batch);
  EXPECT_NEAR(loss(), expected, 1e-12);

  fill_random_grads(agent, rng);
  const std::vector<Eigen::VectorXd> before = grads_of(agent);
  for (int i = 0; i < num_critics; ++i) {
    ParameterStore<double>& store = agent.critic(i).params();
    const auto report = check_loss(
        loss,
        [&] {
          agent.critic_loss(obs_n, b.action, b.reward, next_n, b.terminated, next_noise, true);
        },
        store);
    EXPECT_LE(report.param_error, kFdBound) << "critic " << i << ": " << report.describe();
    EXPECT_EQ(report.params_checked, store.size());
  }
  // y is a constant: the actor, the temperature and the target critics get no gradient.
  const std::vector<Eigen::VectorXd> after = grads_of(agent);
  EXPECT_TRUE(same_bits(after[0], before[0])) << "actor";
  EXPECT_TRUE(same_bits(after[1], before[1])) << "temperature";
  for (int i = 0; i < num_critics; ++i)
    EXPECT_TRUE(same_bits(after[3 + 2 * static_cast<std::size_t>(i)],
                          before[3 + 2 * static_cast<std::size_t>(i)]))
        << "target " << i;
}

TEST(SacGradients, CriticLossOneCritic) { check_critic_loss(1, "simba"); }
TEST(SacGradients, CriticLossTwoCritics) { check_critic_loss(2, "simba"); }
TEST(SacGradients, CriticLossMlpEncoders) { check_critic_loss(2, "mlp"); }

TEST(SacGradients, TemperatureLoss) {
  Agent agent(kObs, kAct, tiny_config(1));
  EXPECT_DOUBLE_EQ(agent.target_entropy(), -1.0);  // -0.5 |A|
  EXPECT_NEAR(agent.alpha(), 0.2, 1e-15);
  for (const double entropy : {1.3, -2.5}) {
    EXPECT_NEAR(agent.temperature_loss(entropy, false), agent.alpha() * (entropy + 1.0), 1e-15);
    const auto report =
        check_loss([&] { return agent.temperature_loss(entropy, false); },
                   [&] { agent.temperature_loss(entropy, true); }, agent.temperature());
    EXPECT_LE(report.param_error, kFdBound) << report.describe();
    EXPECT_EQ(report.params_checked, 1);
  }
  // Entropy above the target pushes alpha down, below it pushes alpha up.
  const double alpha0 = agent.alpha();
  agent.temperature().zero_grad();
  agent.temperature_loss(0.0, true);
  agent.temperature_optimizer().step();
  EXPECT_LT(agent.alpha(), alpha0);
}

// --- 2. Target update.

TEST(SacTargets, StartEqualAndFollowPolyak) {
  for (const int critics : {1, 2}) {
    SacConfig c = tiny_config(critics);
    c.tau = 0.25;
    Agent agent(kObs, kAct, c);
    for (int i = 0; i < critics; ++i) {
      EXPECT_TRUE(
          same_bits(agent.target_critic(i).params().values(), agent.critic(i).params().values()));
      EXPECT_NE(agent.target_critic(i).params().values().data(),
                agent.critic(i).params().values().data());
    }
    if (critics == 2) {
      EXPECT_FALSE(same_bits(agent.critic(0).params().values(), agent.critic(1).params().values()));
    }
    Rng rng(5);
    for (int step = 0; step < 3; ++step) {
      std::vector<Eigen::VectorXd> old_targets;
      for (int i = 0; i < critics; ++i)
        old_targets.push_back(agent.target_critic(i).params().values());
      agent.update(random_batch(rng, 5));
      for (int i = 0; i < critics; ++i) {
        const Eigen::VectorXd& critic = agent.critic(i).params().values();
        const Eigen::VectorXd expected =
            (1.0 - c.tau) * old_targets[static_cast<std::size_t>(i)] + c.tau * critic;
        EXPECT_TRUE(same_bits(agent.target_critic(i).params().values(), expected))
            << "critic " << i << " step " << step;
        EXPECT_FALSE(same_bits(agent.target_critic(i).params().values(), critic));
      }
    }
  }
}

// --- 3. Discount heuristic.

TEST(SacConfigTest, DiscountHeuristic) {
  EXPECT_NEAR(discount_heuristic(1000, 2), 0.99, 1e-15);   // T = 500
  EXPECT_DOUBLE_EQ(discount_heuristic(100, 2), 0.95);      // 0.9 clipped up
  EXPECT_NEAR(discount_heuristic(1000, 1), 0.995, 1e-15);  // T = 1000: at the upper clip
  EXPECT_DOUBLE_EQ(discount_heuristic(100000, 1), 0.995);  // clipped down
  EXPECT_NEAR(discount_heuristic(200), 0.975, 1e-15);      // the default action repeat is 1
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& [steps, repeat] : std::vector<std::pair<double, double>>{
           {0, 1}, {-10, 1}, {100, 0}, {100, -1}, {nan, 1}, {100, nan}, {inf, 1}})
    testing::expect_invalid_argument([&] { discount_heuristic(steps, repeat); },
                                     {"discount_heuristic"});
}

// --- 4. Bootstrapping.

TEST(SacTarget, TerminationStopsBootstrappingTruncationDoesNot) {
  for (const int critics : {1, 2}) {
    Agent agent(kObs, kAct, tiny_config(critics));
    Rng rng(33);
    warm_up(agent, rng);
    const Index batch = 6;
    Batch b = random_batch(rng, batch);
    b.terminated << 1, 0, 1, 0, 0, 1;    // 0 also for transitions cut by a time limit
    b.next_obs.col(2).setConstant(1e3);  // a terminal next state is never looked at
    agent.normalize_batch(b.obs, b.next_obs);
    const Mat obs_n = agent.normalized_obs(), next_n = agent.normalized_next_obs();
    const Mat next_noise = random_matrix(kAct, batch, rng);
    const Mat y = expected_target(agent, b.reward, next_n, b.terminated, next_noise);
    agent.critic_loss(obs_n, b.action, b.reward, next_n, b.terminated, next_noise, false);
    const Mat& got = agent.critic_target();
    ASSERT_EQ(got.rows(), 1);
    ASSERT_EQ(got.cols(), batch);
    for (Index j = 0; j < batch; ++j) {
      if (b.terminated(0, j) == 1.0) {
        EXPECT_EQ(got(0, j), b.reward(0, j)) << "sample " << j;
      } else {
        EXPECT_NEAR(got(0, j), y(0, j), 1e-12) << "sample " << j;
        EXPECT_GT(std::abs(got(0, j) - b.reward(0, j)), 1e-3) << "sample " << j;
      }
    }
  }
}

// --- 5. Update order, reproduced by hand with the public pieces and the same noise.

TEST(SacUpdate, FollowsThePaperOrder) {
  for (const int critics : {1, 2}) {
    const SacConfig c = tiny_config(critics);
    Agent agent(kObs, kAct, c), by_hand(kObs, kAct, c), before(kObs, kAct, c);
    for (Agent* a : {&agent, &by_hand, &before}) {
      Rng data(44);
      warm_up(*a, data);
    }
    Rng data(45);
    const Batch b = random_batch(data, 6);
    ASSERT_TRUE(same_bits(all_values(agent), all_values(by_hand)));

    Rng noise_rng = agent.rng();
    Mat noise(kAct, 6), next_noise(kAct, 6);
    fill_standard_normal(noise, noise_rng);
    fill_standard_normal(next_noise, noise_rng);
    const SacUpdateStats stats = agent.update(b);
    EXPECT_TRUE(agent.rng() == noise_rng) << "update draws exactly noise, then next_noise";

    by_hand.normalize_batch(b.obs, b.next_obs);
    const Mat obs_n = by_hand.normalized_obs(), next_n = by_hand.normalized_next_obs();

    // (1) Actor, with the pre-update critics and alpha.
    by_hand.actor().params().zero_grad();
    const double actor_loss = by_hand.actor_loss(obs_n, noise, true);
    by_hand.actor_optimizer().step();
    const double entropy = -by_hand.actor().log_prob().mean();
    EXPECT_EQ(stats.actor_loss, actor_loss);
    EXPECT_EQ(stats.entropy, entropy);
    EXPECT_TRUE(same_bits(agent.actor().params().values(), by_hand.actor().params().values()));
    {
      Mat a, log_prob;
      next_action(before, obs_n, noise, a, log_prob);
      const Mat in = concat(obs_n, a);
      EXPECT_NEAR(actor_loss, (before.alpha() * log_prob - min_q(before, in, false)).mean(), 1e-12);
      // With the critics after the update the loss would differ.
      EXPECT_GT(std::abs(actor_loss - (before.alpha() * log_prob - min_q(agent, in, false)).mean()),
                1e-9);
    }

    // (2) Temperature, from the entropy of step (1).
    by_hand.temperature().zero_grad();
    EXPECT_EQ(stats.temperature_loss, by_hand.temperature_loss(entropy, true));
    by_hand.temperature_optimizer().step();
    EXPECT_EQ(stats.alpha, by_hand.alpha());
    EXPECT_EQ(agent.alpha(), by_hand.alpha());
    EXPECT_NE(agent.alpha(), before.alpha());

    // (3) Critics, with y from the updated actor and alpha and the pre-Polyak targets.
    const Mat y = expected_target(by_hand, b.reward, next_n, b.terminated, next_noise);
    EXPECT_LE((agent.critic_target() - y).cwiseAbs().maxCoeff(), 1e-12);
    const Mat stale_y = expected_target(before, b.reward, next_n, b.terminated, next_noise);
    EXPECT_GT((agent.critic_target() - stale_y).cwiseAbs().maxCoeff(), 1e-6);
    for (int i = 0; i < critics; ++i) by_hand.critic(i).params().zero_grad();
    EXPECT_EQ(stats.critic_loss, by_hand.critic_loss(obs_n, b.action, b.reward, next_n,
                                                     b.terminated, next_noise, true));
    EXPECT_TRUE(same_bits(agent.critic_target(), by_hand.critic_target()));
    for (int i = 0; i < critics; ++i) by_hand.critic_optimizer(i).step();

    // (4) Polyak.
    by_hand.update_targets();
    EXPECT_TRUE(same_bits(all_values(agent), all_values(by_hand)));
    EXPECT_FALSE(same_bits(all_values(agent), all_values(before)));
    EXPECT_EQ(agent.updates(), before.updates() + 1);
  }
}

// --- 6. Determinism.

TEST(SacUpdate, SameSeedSameBatchesSameBits) {
  for (const int critics : {1, 2}) {
    Agent a(kObs, kAct, tiny_config(critics, 3)), b(kObs, kAct, tiny_config(critics, 3)),
        other(kObs, kAct, tiny_config(critics, 4));
    EXPECT_TRUE(same_bits(all_values(a), all_values(b)));
    EXPECT_FALSE(same_bits(all_values(a), all_values(other)));
    for (Agent* agent : {&a, &b, &other}) {
      Rng data(66);
      warm_up(*agent, data, 5);
    }
    EXPECT_TRUE(same_bits(all_values(a), all_values(b)));
    EXPECT_FALSE(same_bits(all_values(a), all_values(other)));
    const Eigen::VectorXd obs = Eigen::VectorXd::Constant(kObs, 0.5);
    EXPECT_TRUE(same_bits(a.act(obs, false), b.act(obs, false)));
    EXPECT_TRUE(same_bits(a.act(obs, true), b.act(obs, true)));
  }
}

// The update flushes subnormals inside (core/denormals.hpp) and hands the caller back its own
// floating-point state: rounding mode and subnormal handling.
TEST(SacUpdate, RestoresTheCallersFloatingPointState) {
  Agent agent(kObs, kAct, tiny_config(2, 5));
  Rng data(8);
  ASSERT_EQ(std::fesetround(FE_UPWARD), 0);
  warm_up(agent, data, 2);
  EXPECT_EQ(std::fegetround(), FE_UPWARD);
  std::fesetround(FE_TONEAREST);
  EXPECT_FALSE(flushing_denormals());
}

// --- 7. Bad input.

TEST(SacErrors, WrongShapesThrowWithUsefulText) {
  Agent agent(kObs, kAct, tiny_config(2));
  Rng rng(8);
  warm_up(agent, rng, 1);
  const Batch b = random_batch(rng, 5);
  const Eigen::VectorXd values = all_values(agent);
  const Rng rng_before = agent.rng();
  using testing::expect_invalid_argument;
  expect_invalid_argument(
      [&] { agent.update(random_matrix(4, 5, rng), b.action, b.reward, b.next_obs, b.terminated); },
      {"Sac::update", "obs", "4x5", "3xB"});
  expect_invalid_argument(
      [&] { agent.update(b.obs, random_matrix(2, 4, rng), b.reward, b.next_obs, b.terminated); },
      {"Sac::update", "action", "2x4", "2x5"});
  expect_invalid_argument(
      [&] { agent.update(b.obs, random_matrix(3, 5, rng), b.reward, b.next_obs, b.terminated); },
      {"Sac::update", "action", "3x5", "2x5"});
  expect_invalid_argument(
      [&] { agent.update(b.obs, b.action, random_matrix(2, 5, rng), b.next_obs, b.terminated); },
      {"Sac::update", "reward", "2x5", "1x5"});
  expect_invalid_argument(
      [&] { agent.update(b.obs, b.action, b.reward, random_matrix(3, 6, rng), b.terminated); },
      {"Sac::update", "next_obs", "3x6", "3x5"});
  expect_invalid_argument(
      [&] { agent.update(b.obs, b.action, b.reward, b.next_obs, random_matrix(5, 1, rng)); },
      {"Sac::update", "terminated", "5x1", "1x5"});
  expect_invalid_argument(
      [&] { agent.update(Mat(3, 0), Mat(2, 0), Mat(1, 0), Mat(3, 0), Mat(1, 0)); },
      {"Sac::update", "empty"});
  expect_invalid_argument([&] { agent.act(Eigen::VectorXd::Zero(4), true); },
                          {"Sac::act", "observation", "4x1", "3x1"});
  expect_invalid_argument([&] { agent.act(Eigen::VectorXd::Zero(2), false); },
                          {"Sac::act", "observation", "2x1", "3x1"});
  Eigen::VectorXd nan_obs = Eigen::VectorXd::Zero(kObs);
  nan_obs(1) = std::numeric_limits<double>::quiet_NaN();
  try {
    (void)agent.act(nan_obs, false);
    ADD_FAILURE() << "a NaN observation accepted";
  } catch (const std::domain_error& e) {  // a value, not a shape: std::domain_error
    EXPECT_NE(std::string(e.what()).find("Sac::act: observation contains NaN"), std::string::npos)
        << e.what();
  }
  expect_invalid_argument([&] { agent.observe(Eigen::VectorXd::Zero(4)); },
                          {"Sac::observe", "observation", "4x1", "3x1"});
  // A rejected call changes nothing.
  EXPECT_TRUE(same_bits(all_values(agent), values));
  EXPECT_TRUE(agent.rng() == rng_before);
  EXPECT_EQ(agent.updates(), 1);
}

TEST(SacErrors, NonFiniteObservationLeavesStatisticsUnchanged) {
  Agent agent(kObs, kAct, tiny_config(1));
  Rng rng(9);
  warm_up(agent, rng, 0);
  const Eigen::VectorXd mean = agent.rsnorm().mean(), var = agent.rsnorm().var();
  const double count = agent.rsnorm().count();
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    Eigen::VectorXd obs = Eigen::VectorXd::Ones(kObs);
    obs(2) = bad;
    EXPECT_THROW(agent.observe(obs), std::domain_error);
  }
  EXPECT_TRUE(same_bits(agent.rsnorm().mean(), mean));
  EXPECT_TRUE(same_bits(agent.rsnorm().var(), var));
  EXPECT_EQ(agent.rsnorm().count(), count);
}

// Issue 23 item 8: Sac::observe names the observation, not the RSNorm layer, when an entry is not
// finite (e.g. an environment's reset() returned NaN), and refuses one whose square overflows
// the statistics (1e200 in double made the variance infinite without a word). Nothing changes.
TEST(SacErrors, ObserveNamesTheObservationAndRefusesAnOverflowingOne) {
  Agent agent(kObs, kAct, tiny_config(1));
  Rng rng(9);
  warm_up(agent, rng, 0);
  const Eigen::VectorXd mean = agent.rsnorm().mean(), var = agent.rsnorm().var();
  const double count = agent.rsnorm().count();
  const auto expect_message = [&](const Eigen::VectorXd& obs, const std::string& expected) {
    try {
      agent.observe(obs);
      ADD_FAILURE() << "observe took " << obs.transpose();
    } catch (const std::domain_error& e) {
      EXPECT_EQ(std::string(e.what()), expected);
    }
    EXPECT_TRUE(same_bits(agent.rsnorm().mean(), mean));
    EXPECT_TRUE(same_bits(agent.rsnorm().var(), var));
    EXPECT_EQ(agent.rsnorm().count(), count);
  };
  Eigen::VectorXd obs = Eigen::VectorXd::Ones(kObs);
  obs(2) = std::numeric_limits<double>::quiet_NaN();
  expect_message(obs,
                 "Sac::observe: the observation is not finite: entry 2 is nan; the RSNorm "
                 "statistics are unchanged");
  obs(2) = 1e200;
  expect_message(obs,
                 "Sac::observe: RunningNorm 'rsnorm': the batch would make the variance of row 2 "
                 "non-finite (inf; the batch's values in that row reach 1e+200); statistics "
                 "unchanged");
  // In float, 1e200 is beyond the scalar's range: refused as not finite in the agent's scalar.
  Sac<float> small(kObs, kAct, tiny_config(1));
  try {
    small.observe(obs);
    ADD_FAILURE() << "a float agent took 1e200";
  } catch (const std::domain_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "Sac::observe: the observation is not finite in the agent's scalar: entry 2 is "
              "1e+200; the RSNorm statistics are unchanged");
  }
  EXPECT_EQ(small.rsnorm().count(), RunningNorm<float>::kInitialCount);
}

TEST(SacErrors, InvalidConfigThrows) {
  const auto expect_rejected = [](const SacConfig& c, const std::string& fragment) {
    testing::expect_invalid_argument([&] { validate(c); }, {fragment});
    testing::expect_invalid_argument([&] { Agent agent(kObs, kAct, c); }, {fragment});
  };
  SacConfig c = tiny_config(1);
  c.num_critics = 3;
  expect_rejected(c, "num_critics");
  c = tiny_config(1);
  c.num_critics = 0;
  expect_rejected(c, "num_critics");
  c = tiny_config(1);
  c.actor.arch = "cnn";
  expect_rejected(c, "cnn");
  c = tiny_config(1);
  c.critic.arch = "cnn";
  expect_rejected(c, "cnn");
  c = tiny_config(1);
  c.actor_lr = -1e-4;
  expect_rejected(c, "actor_lr");
  c = tiny_config(1);
  c.critic_lr = std::numeric_limits<double>::quiet_NaN();
  expect_rejected(c, "critic_lr");
  c = tiny_config(1);
  c.tau = 1.5;
  expect_rejected(c, "tau");
  c = tiny_config(1);
  c.initial_temperature = 0;
  expect_rejected(c, "initial_temperature");
  testing::expect_invalid_argument([] { Agent agent(0, kAct, tiny_config(1)); }, {"dimension"});
  EXPECT_NO_THROW(validate(SacConfig{}));
}

// Everything an update may change: parameters (actor, critics, targets, log_alpha), the three
// optimisers' moments and step counts, the random engine and the update count.
struct AgentSnapshot {
  Eigen::VectorXd values;
  std::vector<Eigen::VectorXd> moments;
  std::vector<std::int64_t> steps;
  Rng rng;
  std::int64_t updates = 0;
  double alpha = 0;
};

AgentSnapshot snapshot(Agent& agent) {
  AgentSnapshot s;
  s.values = all_values(agent);
  const auto add = [&](const AdamW<double>& opt) {
    s.moments.push_back(opt.exp_avg());
    s.moments.push_back(opt.exp_avg_sq());
    s.steps.push_back(opt.step_count());
  };
  add(agent.actor_optimizer());
  for (int i = 0; i < agent.num_critics(); ++i) add(agent.critic_optimizer(i));
  add(agent.temperature_optimizer());
  s.rng = agent.rng();
  s.updates = agent.updates();
  s.alpha = agent.alpha();
  return s;
}

void expect_same(const AgentSnapshot& a, const AgentSnapshot& b) {
  EXPECT_TRUE(same_bits(a.values, b.values));
  ASSERT_EQ(a.moments.size(), b.moments.size());
  for (std::size_t i = 0; i < a.moments.size(); ++i)
    EXPECT_TRUE(same_bits(a.moments[i], b.moments[i])) << "moment " << i;
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_TRUE(a.rng == b.rng);
  EXPECT_EQ(a.updates, b.updates);
  EXPECT_EQ(a.alpha, b.alpha);
}

// Issue 9: an update on a batch with a NaN observation or reward turned every parameter NaN.
TEST(SacErrors, UpdateRefusesNonFiniteBatchesAndLeavesTheAgentExactlyAsBefore) {
  Agent agent(kObs, kAct, tiny_config(2));
  Rng rng(21);
  warm_up(agent, rng);
  const AgentSnapshot before = snapshot(agent);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const auto refused = [&](Batch b, const std::string& what) {
    try {
      agent.update(b);
      ADD_FAILURE() << "no exception for a non-finite " << what;
    } catch (const std::domain_error& e) {
      EXPECT_NE(std::string(e.what()).find("Sac::update: " + what), std::string::npos) << e.what();
    }
    expect_same(snapshot(agent), before);
  };
  Batch b = random_batch(rng, 5);
  b.obs(1, 3) = nan;
  refused(b, "obs(1, 3)");
  b = random_batch(rng, 5);
  b.reward(0, 2) = nan;
  refused(b, "reward(0, 2)");
  b = random_batch(rng, 5);
  b.next_obs(0, 4) = -inf;
  refused(b, "next_obs(0, 4)");
  b = random_batch(rng, 5);
  b.action(1, 0) = inf;
  refused(b, "action(1, 0)");
  b = random_batch(rng, 5);
  b.terminated(0, 1) = nan;
  refused(b, "terminated(0, 1)");
  b = random_batch(rng, 5);
  b.terminated(0, 1) = 2;
  refused(b, "terminated(0, 1)");
  // The agent still trains on a good batch afterwards.
  agent.update(random_batch(rng, 5));
  EXPECT_TRUE(all_values(agent).allFinite());
  EXPECT_EQ(agent.updates(), before.updates + 1);
}

// Issue 9: act checked finiteness in double and then cast to float, so 1e39 gave a NaN action.
TEST(SacErrors, ActRefusesObservationsBeyondTheScalarsRange) {
  Sac<float> agent(kObs, kAct, tiny_config(1));
  const Rng rng_before = agent.rng();
  Eigen::VectorXd obs = Eigen::VectorXd::Ones(kObs);
  obs(0) = 1e39;
  for (const bool deterministic : {true, false}) {
    try {
      (void)agent.act(obs, deterministic);
      ADD_FAILURE() << "1e39 accepted in float";
    } catch (const std::domain_error& e) {
      EXPECT_NE(std::string(e.what()).find("Sac::act"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("scalar"), std::string::npos) << e.what();
    }
  }
  EXPECT_TRUE(agent.rng() == rng_before);
  // Finite in float, but the first Linear layer overflows: refused too, and the engine is as
  // before.
  obs(0) = 3e38;
  for (const bool deterministic : {true, false})
    EXPECT_THROW(agent.act(obs, deterministic), std::domain_error);
  EXPECT_TRUE(agent.rng() == rng_before);
  obs(0) = 1e6;
  EXPECT_TRUE(agent.act(obs, true).allFinite());
}

// Issue 9: replay_ratio 1e17 hung the loop; batch sizes and capacities >= 2^31 ended in a bare
// std::bad_alloc.
TEST(SacErrors, ConfigBoundsAreCheckedNamingTheFieldAndTheLimit) {
  const auto rejected = [](const SacConfig& c, std::initializer_list<std::string> fragments) {
    testing::expect_invalid_argument([&] { validate(c); }, fragments);
    testing::expect_invalid_argument([&] { Sac<float> agent(kObs, kAct, c); }, fragments);
  };
  SacConfig c = tiny_config(1);
  c.replay_ratio = 1e17;
  rejected(c, {"replay_ratio", "[0, 1024]", "1e+17"});
  c.replay_ratio = std::numeric_limits<double>::infinity();
  rejected(c, {"replay_ratio"});
  c.replay_ratio = SacConfig::kMaxReplayRatio;
  EXPECT_NO_THROW(validate(c));
  c = tiny_config(1);
  c.batch_size = Index{1} << 31;
  rejected(c, {"batch_size", "[1, 1048576]", "2147483648"});
  c = tiny_config(1);
  c.buffer_capacity = Index{1} << 31;
  rejected(c, {"buffer_capacity", "[1, 1073741824]", "2147483648"});
  c.buffer_capacity = std::numeric_limits<Index>::max();
  rejected(c, {"buffer_capacity"});
}

// --- Batched acting (issue 10 item 7).

// act_batch draws what N single calls draw (column by column), leaves the engine where they would,
// equals the actor's batched products on those draws bit for bit, agrees with the single calls to
// rounding (bit for bit for one column) and changes no RSNorm statistic.
template <typename Scalar>
void check_act_batch(double single_call_tolerance) {
  Sac<Scalar> agent(kObs, kAct, tiny_config(2));
  Rng rng(31);
  for (int i = 0; i < 20; ++i) agent.observe(random_batch(rng, 1).obs.col(0));
  const Eigen::VectorXd mean = agent.rsnorm().mean();
  const double count = agent.rsnorm().count();
  for (const Index n : {1, 2, 7, 33}) {
    const Mat obs = random_batch(rng, n).obs;
    const Matrix<Scalar> obs_n = agent.rsnorm().predict(obs.cast<Scalar>());
    for (const bool deterministic : {true, false}) {
      const Rng start = agent.rng();
      const Mat batch = agent.act_batch(obs, deterministic);
      ASSERT_EQ(batch.rows(), kAct);
      ASSERT_EQ(batch.cols(), n);
      const Rng after_batch = agent.rng();

      Rng draws = start;
      Matrix<Scalar> noise(kAct, n);
      fill_standard_normal(noise, draws);
      const Matrix<Scalar> by_actor =
          deterministic ? agent.actor().deterministic(obs_n) : agent.actor().sample(obs_n, noise);
      EXPECT_TRUE(same_bits(batch, by_actor.template cast<double>())) << n;
      EXPECT_TRUE(after_batch == (deterministic ? start : draws)) << n;

      agent.rng() = start;
      Mat single(kAct, n);
      for (Index j = 0; j < n; ++j) single.col(j) = agent.act(obs.col(j), deterministic);
      EXPECT_TRUE(agent.rng() == after_batch) << n;
      if (n == 1)
        EXPECT_TRUE(same_bits(batch, single));
      else
        EXPECT_LE((batch - single).cwiseAbs().maxCoeff(), single_call_tolerance) << n;
      EXPECT_TRUE((batch.array().abs() <= 1.0).all());
    }
  }
  EXPECT_TRUE(same_bits(agent.rsnorm().mean(), mean));
  EXPECT_EQ(agent.rsnorm().count(), count);
}

TEST(SacActBatch, DrawsWhatSingleCallsDrawAndAgreesWithThemInDouble) {
  check_act_batch<double>(1e-12);
}

TEST(SacActBatch, DrawsWhatSingleCallsDrawAndAgreesWithThemInFloat) {
  check_act_batch<float>(1e-5);
}

TEST(SacActBatch, RefusesBadBatchesChangingNothing) {
  Sac<float> agent(kObs, kAct, tiny_config(1));
  const Rng before = agent.rng();
  Mat obs = Mat::Ones(kObs, 4);
  obs(2, 3) = 1e39;  // beyond float: a value, std::domain_error
  for (const bool deterministic : {true, false})
    EXPECT_THROW(agent.act_batch(obs, deterministic), std::domain_error);
  obs(2, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(agent.act_batch(obs, false), std::domain_error);
  obs(2, 3) = 1;
  obs(0, 3) = 3e38;  // finite in float, overflows the actor (as in ActRefuses... above)
  for (const bool deterministic : {true, false})
    EXPECT_THROW(agent.act_batch(obs, deterministic), std::domain_error);
  testing::expect_invalid_argument([&] { agent.act_batch(Mat::Ones(kObs + 1, 4), true); },
                                   {"Sac::act_batch", "observations", "4x4", "3xB"});
  testing::expect_invalid_argument([&] { agent.act_batch(Mat(kObs, 0), true); },
                                   {"Sac::act_batch", "0 columns"});
  EXPECT_TRUE(agent.rng() == before);
}

// --- Task-dependent defaults resolved from the environment (issue 10 item 7). Before, a user's
// own SacConfig silently got gamma = 0.99 and one critic.

SacConfig unset_task_fields() {
  SacConfig c = tiny_config(1);
  c.num_critics.reset();
  c.gamma.reset();
  return c;
}

TEST(SacTaskDefaults, ATerminatingEnvironmentGetsTwoCriticsANonTerminatingOneOne) {
  ASSERT_TRUE(envs::MountainCarContinuous().can_terminate());
  ASSERT_FALSE(envs::Pendulum().can_terminate());
  const Sac<float> terminating(envs::MountainCarContinuous(), unset_task_fields());
  EXPECT_EQ(terminating.config().num_critics, std::optional<int>(2));
  EXPECT_EQ(terminating.num_critics(), 2);
  const Sac<float> endless(envs::Pendulum(), unset_task_fields());
  EXPECT_EQ(endless.config().num_critics, std::optional<int>(1));
  EXPECT_EQ(endless.num_critics(), 1);
  EXPECT_EQ(endless.observation_dim(), 3);
  EXPECT_EQ(endless.action_dim(), 1);
}

TEST(SacTaskDefaults, GammaFollowsTheEpisodeLengthByTheDiscountHeuristic) {
  const Sac<float> long_task(TaskSpec{kObs, kAct, 1000, false}, unset_task_fields());
  ASSERT_TRUE(long_task.config().gamma.has_value());
  EXPECT_EQ(*long_task.config().gamma, discount_heuristic(1000));
  EXPECT_EQ(*long_task.config().gamma, 0.995);
  const Sac<float> short_task(TaskSpec{kObs, kAct, 200, false}, unset_task_fields());
  EXPECT_EQ(*short_task.config().gamma, discount_heuristic(200));
  EXPECT_DOUBLE_EQ(*short_task.config().gamma, 0.975);
  // From an environment: Pendulum's 200 steps, MountainCar's 999.
  EXPECT_EQ(*Sac<float>(envs::Pendulum(), unset_task_fields()).config().gamma,
            discount_heuristic(200));
  EXPECT_EQ(*Sac<float>(envs::MountainCarContinuous(), unset_task_fields()).config().gamma,
            discount_heuristic(envs::mountain_car::kMaxEpisodeSteps));
  // The resolved discount is the one the critic's target uses.
  Agent agent(TaskSpec{kObs, kAct, 200, true}, unset_task_fields());
  Rng rng(41);
  warm_up(agent, rng, 1);
  const Batch b = random_batch(rng, 4);
  agent.update(b);
  EXPECT_EQ(*agent.config().gamma, discount_heuristic(200));
}

TEST(SacTaskDefaults, AnExplicitUserValueWins) {
  SacConfig c = unset_task_fields();
  c.num_critics = 1;
  c.gamma = 0.9;
  const Sac<float> agent(envs::MountainCarContinuous(), c);
  EXPECT_EQ(agent.num_critics(), 1);
  EXPECT_EQ(*agent.config().gamma, 0.9);
  c = unset_task_fields();
  c.num_critics = 2;
  const SacConfig r = resolve(c, TaskSpec{kObs, kAct, 1000, false});
  EXPECT_EQ(r.num_critics, std::optional<int>(2));
  EXPECT_EQ(r.gamma, std::optional<double>(0.995));
}

TEST(SacTaskDefaults, BareDimensionsNeedBothChoicesSet) {
  testing::expect_invalid_argument([] { Sac<float> a(kObs, kAct, unset_task_fields()); },
                                   {"SacConfig.num_critics is unset", "Sac(env, config)"});
  SacConfig c = unset_task_fields();
  c.num_critics = 2;
  testing::expect_invalid_argument([&] { Sac<float> a(kObs, kAct, c); },
                                   {"SacConfig.gamma is unset"});
  c.gamma = 0.99;
  EXPECT_NO_THROW(Sac<float>(kObs, kAct, c));
  // A task without a positive episode length cannot give a discount.
  testing::expect_invalid_argument(
      [] {
        Sac<float> a(TaskSpec{kObs, kAct, 0, false}, unset_task_fields());
      },
      {"max_episode_steps must be positive"});
}

// --- 8. RSNorm.

TEST(SacRsnorm, OnlyObserveChangesStatistics) {
  Agent agent(kObs, kAct, tiny_config(2));
  Rng rng(10);
  warm_up(agent, rng, 0);
  const Eigen::VectorXd mean = agent.rsnorm().mean(), var = agent.rsnorm().var();
  const double count = agent.rsnorm().count();
  const auto unchanged = [&] {
    return same_bits(agent.rsnorm().mean(), mean) && same_bits(agent.rsnorm().var(), var) &&
           agent.rsnorm().count() == count;
  };

  const Eigen::VectorXd obs = (Eigen::VectorXd(kObs) << 4.0, -1.0, 2.5).finished();
  const Mat obs_n = agent.rsnorm().predict(obs);
  EXPECT_TRUE(same_bits(agent.act(obs, true), agent.actor().deterministic(obs_n)));
  Rng noise_rng = agent.rng();
  Mat noise(kAct, 1);
  fill_standard_normal(noise, noise_rng);
  EXPECT_TRUE(same_bits(agent.act(obs, false), agent.actor().sample(obs_n, noise)));
  EXPECT_TRUE(agent.rng() == noise_rng);
  EXPECT_TRUE(unchanged()) << "act changed the statistics";

  const Batch b = random_batch(rng, 5);
  agent.update(b);
  EXPECT_TRUE(unchanged()) << "update changed the statistics";
  // The batch was normalised with the current statistics, s and s' alike.
  const Eigen::ArrayXd inv_std = (var.array() + agent.rsnorm().eps()).rsqrt();
  EXPECT_LE(
      (agent.normalized_obs() - ((b.obs.colwise() - mean).array().colwise() * inv_std).matrix())
          .cwiseAbs()
          .maxCoeff(),
      1e-12);
  EXPECT_LE((agent.normalized_next_obs() -
             ((b.next_obs.colwise() - mean).array().colwise() * inv_std).matrix())
                .cwiseAbs()
                .maxCoeff(),
            1e-12);

  agent.observe(obs);
  EXPECT_EQ(agent.rsnorm().count(), count + 1.0);
  EXPECT_FALSE(same_bits(agent.rsnorm().mean(), mean));
  EXPECT_FALSE(same_bits(agent.rsnorm().var(), var));
  const Eigen::VectorXd expected_mean = mean + (obs - mean) / (count + 1.0);
  EXPECT_LE((agent.rsnorm().mean() - expected_mean).cwiseAbs().maxCoeff(), 1e-12);
}

// The float agent runs one update end to end and stays finite.
TEST(SacFloat, UpdateAndActStayFinite) {
  SacConfig c = tiny_config(2);
  Sac<float> agent(kObs, kAct, c);
  Rng rng(12);
  for (int i = 0; i < 10; ++i) agent.observe(random_batch(rng, 1).obs.col(0));
  const Batch b = random_batch(rng, 5);
  const SacUpdateStats stats =
      agent.update(b.obs.cast<float>(), b.action.cast<float>(), b.reward.cast<float>(),
                   b.next_obs.cast<float>(), b.terminated.cast<float>());
  EXPECT_TRUE(std::isfinite(stats.actor_loss) && std::isfinite(stats.critic_loss) &&
              std::isfinite(stats.temperature_loss) && std::isfinite(stats.q_mean));
  const Eigen::VectorXd a = agent.act(b.obs.col(0), false);
  EXPECT_TRUE(a.allFinite());
  EXPECT_TRUE((a.array().abs() <= 1.0).all());
}

// --- 9. The allocation-free acting path: act() into the caller's vector, the networks' infer().

TEST(SacActInto, SameBitsAndDrawsAsTheReturningCall) {
  Agent a(kObs, kAct, tiny_config(2)), b(kObs, kAct, tiny_config(2));
  Rng rng_a(13), rng_b(13);
  warm_up(a, rng_a);
  warm_up(b, rng_b);
  const Batch t = random_batch(rng_a, 4);
  Eigen::VectorXd out(kAct);
  for (Index j = 0; j < t.obs.cols(); ++j) {
    for (bool deterministic : {true, false, false}) {
      b.act(t.obs.col(j), deterministic, out);
      EXPECT_TRUE(same_bits(a.act(t.obs.col(j), deterministic), out)) << j << deterministic;
    }
    // An update between two acts (another batch size in the networks' training buffers) changes
    // nothing in the acting buffers' results.
    a.update(t);
    b.update(t);
  }
  EXPECT_TRUE(a.rng() == b.rng());
  EXPECT_TRUE(same_bits(a.act_batch(t.obs, true), b.act_batch(t.obs, true)));

  Eigen::VectorXd wrong = Eigen::VectorXd::Constant(kAct + 1, 5.0);
  const Rng before = b.rng();
  testing::expect_invalid_argument([&] { b.act(t.obs.col(0), false, wrong); },
                                   {"Sac::act", "action", "3x1", "2x1"});
  EXPECT_TRUE((wrong.array() == 5.0).all());
  EXPECT_TRUE(b.rng() == before);
}

// infer() gives predict()'s bits, at any batch size, and leaves forward's caches to backward.
TEST(NetworksInfer, MatchesPredictAndLeavesTheTrainingCachesAlone) {
  for (const std::string arch : {"simba", "mlp"}) {
    SCOPED_TRACE(arch);
    Rng rng(14);
    Critic<double> critic(kObs, kAct, {arch, 12, 2}, rng);
    Actor<double> actor(kObs, kAct, {arch, 8, 1}, rng);
    Critic<double> critic_ref = critic.clone();
    Actor<double> actor_ref = actor.clone();
    const Mat x = random_matrix(kObs + kAct, 6, rng), s = random_matrix(kObs, 6, rng);
    const Mat noise = random_matrix(kAct, 6, rng), dq = random_matrix(1, 6, rng);
    const Mat d_action = random_matrix(kAct, 6, rng), d_log_prob = random_matrix(1, 6, rng);

    for (Critic<double>* c : {&critic, &critic_ref}) {
      c->params().zero_grad();
      c->forward(x);
    }
    for (Actor<double>* a : {&actor, &actor_ref}) {
      a->params().zero_grad();
      a->forward(s, noise);
    }
    for (Index b : {1, 3, 1}) {
      const Mat xb = random_matrix(kObs + kAct, b, rng), sb = random_matrix(kObs, b, rng);
      const Mat nb = random_matrix(kAct, b, rng);
      EXPECT_TRUE(same_bits(critic.infer(xb), critic.predict(xb))) << b;
      EXPECT_TRUE(same_bits(actor.infer_deterministic(sb), actor.deterministic(sb))) << b;
      EXPECT_TRUE(same_bits(actor.infer_sample(sb, nb), actor.sample(sb, nb))) << b;
    }
    critic.backward(dq);
    critic_ref.backward(dq);
    actor.backward(d_action, d_log_prob);
    actor_ref.backward(d_action, d_log_prob);
    EXPECT_TRUE(same_bits(critic.params().grads(), critic_ref.params().grads()));
    EXPECT_TRUE(same_bits(actor.params().grads(), actor_ref.params().grads()));
  }
}

}  // namespace
}  // namespace sac_test
}  // namespace simba
