// SimbaV2's actor, critic and critic loss against an independent PyTorch implementation
// (issue 11, item 3): tests/data/simbav2_fixture.txt, written by
// tests/data/make_simbav2_fixture.py from REFERENCE_V2.md's formulas (float64 autograd), holds
// fixed weights and inputs at small sizes and what PyTorch computes from them. The library's
// double networks are given the same weights (by group name) and must agree to 1e-10.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "simba/rl/c51_losses.hpp"
#include "simba/rl/simbav2_sac.hpp"
#include "simba/v2/simbav2_networks.hpp"

namespace simba {
namespace v2_torch_agreement_test {
namespace {

// The fixture's sizes (see the script).
constexpr Index kObs = 3, kAct = 2;
const SimbaV2NetworkConfig kActorConfig{8, 1, 4};
const SimbaV2NetworkConfig kCriticConfig{8, 2, 4};

// Each entry must satisfy |actual - expected| <= kRelTol * max(|expected|, kFloor): relative
// 1e-10, and for entries below kFloor in magnitude (gradients that cancel to near 0, target mass
// near 0) an absolute 1e-10 * kFloor. The worst ratio |actual - expected| / max(|expected|, kFloor)
// of each quantity is printed.
constexpr double kRelTol = 1e-10;
constexpr double kFloor = 1e-6;

using Fixture = std::map<std::string, Eigen::MatrixXd>;

// Lines "name rows cols values..." (column-major).
Fixture read_fixture() {
  std::ifstream in(std::string(SIMBA_TEST_DATA_DIR) + "/simbav2_fixture.txt");
  EXPECT_TRUE(in.good()) << "simbav2_fixture.txt is missing";
  Fixture m;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string name;
    Index rows = 0, cols = 0;
    fields >> name >> rows >> cols;
    Eigen::MatrixXd v(rows, cols);
    for (Index k = 0; k < v.size(); ++k) fields >> v(k);
    EXPECT_FALSE(fields.fail()) << "bad fixture line for " << name;
    m[name] = v;
  }
  return m;
}

const Fixture& fixture() {
  static const Fixture f = read_fixture();
  return f;
}

const Eigen::MatrixXd& fx(const std::string& name) {
  const auto it = fixture().find(name);
  if (it == fixture().end()) throw std::out_of_range("simbav2_fixture.txt has no " + name);
  return it->second;
}

// Number of fixture entries whose name starts with `prefix`.
std::size_t count_prefixed(const std::string& prefix) {
  std::size_t n = 0;
  for (const auto& [name, m] : fixture())
    if (name.compare(0, prefix.size(), prefix) == 0) ++n;
  return n;
}

// Compares entry by entry (see kRelTol) and returns the worst ratio.
double compare(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& expected,
               const std::string& what) {
  EXPECT_EQ(actual.rows(), expected.rows()) << what;
  EXPECT_EQ(actual.cols(), expected.cols()) << what;
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) return INFINITY;
  double worst = 0;
  for (Index k = 0; k < expected.size(); ++k) {
    const double ratio =
        std::abs(actual(k) - expected(k)) / std::max(std::abs(expected(k)), kFloor);
    worst = std::max(worst, ratio);
    EXPECT_LE(ratio, kRelTol) << what << "(" << k << "): " << actual(k) << " vs PyTorch "
                              << expected(k);
  }
  return worst;
}

// The worst ratio of each quantity, printed by each test.
class Report {
 public:
  void add(const std::string& quantity, double worst) {
    double& w = worst_[quantity];
    w = std::max(w, worst);
  }
  void compare(const std::string& quantity, const Eigen::MatrixXd& actual,
               const std::string& expected) {
    add(quantity, v2_torch_agreement_test::compare(actual, fx(expected), expected));
  }
  void compare(const std::string& quantity, const Eigen::MatrixXd& actual,
               const Eigen::MatrixXd& expected, const std::string& what) {
    add(quantity, v2_torch_agreement_test::compare(actual, expected, what));
  }
  ~Report() {
    for (const auto& [q, w] : worst_)
      std::printf("  %-40s worst relative error %.2e\n", q.c_str(), w);
  }

 private:
  std::map<std::string, double> worst_;
};

// Sets every group of `store` to the fixture's "<net>/<group name>"; the fixture must hold
// exactly those groups for `net`.
void load(ParameterStore<double>& store, const std::string& net) {
  for (const auto& g : store.groups()) {
    const Eigen::MatrixXd& v = fx(net + "/" + g.name);
    ASSERT_EQ(v.rows(), g.rows) << g.name;
    ASSERT_EQ(v.cols(), g.cols) << g.name;
    store.value(store.find(g.name)) = v;
  }
  EXPECT_EQ(count_prefixed(net + "/"), store.groups().size()) << net;
}

// Every group's gradient against the fixture's "<prefix><group name>".
void compare_grads(Report& report, const std::string& quantity, const ParameterStore<double>& store,
                   const std::string& prefix) {
  for (const auto& g : store.groups())
    report.compare(quantity, store.grad(store.find(g.name)), prefix + g.name);
  EXPECT_EQ(count_prefixed(prefix), store.groups().size()) << prefix;
}

TEST(V2TorchAgreement, ActorOutputsAndGradients) {
  Rng rng(1);
  SimbaV2Actor<double> actor(kObs, kAct, kActorConfig, rng);
  load(actor.params(), "actor");
  const Eigen::MatrixXd& obs = fx("obs");
  const Eigen::MatrixXd& noise = fx("noise");
  Report report;
  actor.params().zero_grad();
  actor.forward(obs, noise);
  const auto& head = actor.head();
  report.compare("actor mean", head.mean(), "actor.mean");
  report.compare("actor log_std", head.log_std(), "actor.log_std");
  report.compare("actor pre-tanh sample", head.pre_tanh(), "actor.pre_tanh");
  report.compare("actor action", head.action(), "actor.action");
  report.compare("actor log_prob", actor.log_prob(), "actor.log_prob");
  const Eigen::MatrixXd d_obs = actor.backward(fx("up_action"), fx("up_log_prob"));
  report.compare("actor d loss / d obs", d_obs, "actor.grad_input");
  compare_grads(report, "actor parameter gradients", actor.params(), "actor.grad/");
  // The cache-free paths.
  report.compare("actor encoder features", actor.encoder().predict(obs), "actor.features");
  report.compare("actor deterministic", actor.deterministic(obs), "actor.deterministic");
  const auto sample = actor.sample(obs, noise);
  report.compare("actor action", sample.action, "actor.action");
  report.compare("actor log_prob", sample.log_prob, "actor.log_prob");
}

TEST(V2TorchAgreement, CriticOutputsAndGradients) {
  Rng rng(2);
  SimbaV2Critic<double> critic(kObs, kAct, kCriticConfig, rng);
  ASSERT_EQ(critic.atoms(), 101);
  load(critic.params(), "critic0");
  const Eigen::MatrixXd& x = fx("critic_input");
  Report report;
  critic.params().zero_grad();
  const Eigen::MatrixXd log_p = critic.forward(x);
  report.compare("critic log-probabilities", log_p, "critic.log_probs");
  report.compare("critic expected Q", critic.q(), "critic.q");
  const Eigen::MatrixXd d_x = critic.backward(fx("up_log_probs"), fx("up_q"));
  report.compare("critic d loss / d input", d_x, "critic.grad_input");
  compare_grads(report, "critic parameter gradients", critic.params(), "critic.grad/");
  report.compare("critic encoder features", critic.encoder().predict(x), "critic.features");
  report.compare("critic log-probabilities", critic.predict(x), "critic.log_probs");
  report.compare("critic expected Q", critic.predict_q(x), "critic.q");
}

// SimbaV2Sac::critic_loss with two critics, their targets and the actor set to the fixture's
// weights, on normalised observations and scaled rewards as update() hands them over.
TEST(V2TorchAgreement, FullCriticLossAndGradients) {
  SimbaV2SacConfig config;
  config.actor = kActorConfig;
  config.critic = kCriticConfig;
  config.num_critics = 2;
  config.gamma = fx("gamma")(0, 0);
  SimbaV2Sac<double> agent(kObs, kAct, config);
  load(agent.actor().params(), "actor");
  for (int i = 0; i < 2; ++i) {
    load(agent.critic(i).params(), "critic" + std::to_string(i));
    load(agent.target_critic(i).params(), "target" + std::to_string(i));
    agent.critic(i).params().zero_grad();
  }
  agent.temperature().values()(0) = fx("log_alpha")(0, 0);
  Report report;
  const double loss = agent.critic_loss(fx("obs"), fx("action"), fx("reward"), fx("next_obs"),
                                        fx("terminated"), fx("next_noise"), true);
  report.compare("critic loss (CE1 + CE2)", Eigen::MatrixXd::Constant(1, 1, loss), "loss.value");
  report.compare("next log pi(a'|s')", agent.actor().log_prob(), "loss.next_log_prob");
  report.compare("target critics' expected Q", agent.target_critic(0).q(), "loss.target_q0");
  report.compare("target critics' expected Q", agent.target_critic(1).q(), "loss.target_q1");
  report.compare("projected target distribution", agent.projected_target(), "loss.projected");
  for (int i = 0; i < 2; ++i)
    compare_grads(report, "critic loss parameter gradients", agent.critic(i).params(),
                  "loss.grad" + std::to_string(i) + "/");
  // The fixture takes the targets from both target critics (not one twice).
  const Eigen::MatrixXd& q0 = fx("loss.target_q0");
  const Eigen::MatrixXd& q1 = fx("loss.target_q1");
  EXPECT_TRUE((q1.array() < q0.array()).any() && (q0.array() < q1.array()).any());
}

// The same loss from the free functions a user's own update would call (rl/c51_losses.hpp), on
// networks holding the fixture's weights: the lower-target choice over the two target critics
// (fold_lower_categorical), the projection (project_categorical), the cross-entropy on each
// critic's logits (categorical_cross_entropy_logits) and its gradient through the critic.
TEST(V2TorchAgreement, C51FunctionsReproduceTheCriticLoss) {
  Rng rng(3);
  SimbaV2Actor<double> actor(kObs, kAct, kActorConfig, rng);
  load(actor.params(), "actor");
  std::vector<SimbaV2Critic<double>> critics, targets;
  for (int i = 0; i < 2; ++i) {
    critics.emplace_back(kObs, kAct, kCriticConfig, rng);
    targets.emplace_back(kObs, kAct, kCriticConfig, rng);
    load(critics.back().params(), "critic" + std::to_string(i));
    load(targets.back().params(), "target" + std::to_string(i));
    critics.back().params().zero_grad();
  }
  const double alpha = std::exp(fx("log_alpha")(0, 0));
  const Index batch = fx("obs").cols();
  Eigen::MatrixXd in(kObs + kAct, batch);
  in.topRows(kObs) = fx("next_obs");
  in.bottomRows(kAct) = actor.forward(fx("next_obs"), fx("next_noise"));
  Eigen::MatrixXd min_q, lower;
  Eigen::Matrix<int, 1, Eigen::Dynamic> argmin;
  for (int i = 0; i < 2; ++i) {
    targets[static_cast<std::size_t>(i)].forward(in);
    fold_lower_categorical<double>(targets[static_cast<std::size_t>(i)].q(),
                                   targets[static_cast<std::size_t>(i)].probs(), i, min_q, argmin,
                                   lower);
  }
  const Eigen::MatrixXd entropy = alpha * actor.log_prob();
  Eigen::MatrixXd projected(critics[0].atoms(), batch);
  project_categorical<double>(CategoricalSupport{}, lower, fx("reward"), fx("terminated"), entropy,
                              fx("gamma")(0, 0), projected);
  Report report;
  report.compare("lower target Q", min_q,
                 fx("loss.target_q0").cwiseMin(fx("loss.target_q1")).eval(), "min target Q");
  report.compare("projected target distribution", projected, "loss.projected");
  in.topRows(kObs) = fx("obs");
  in.bottomRows(kAct) = fx("action");
  double loss = 0;
  Eigen::MatrixXd log_p, p, d_logits;
  for (int i = 0; i < 2; ++i) {
    auto& c = critics[static_cast<std::size_t>(i)];
    c.forward(in);
    loss += categorical_cross_entropy_logits<double>(projected, c.logits(), log_p, p, &d_logits);
    c.encoder().backward(c.head().branch().backward(d_logits));
    compare_grads(report, "critic loss parameter gradients", c.params(),
                  "loss.grad" + std::to_string(i) + "/");
  }
  report.compare("critic loss (CE1 + CE2)", Eigen::MatrixXd::Constant(1, 1, loss), "loss.value");
}

}  // namespace
}  // namespace v2_torch_agreement_test
}  // namespace simba
