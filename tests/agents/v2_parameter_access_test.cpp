// Raw head outputs and every sub-layer's parameters reachable through documented accessors: the
// critic head's logits, the policy heads' raw log-std (SimbaV2 and SimBa), and each parameter view
// of SimbaV2Encoder, HyperLerpBlock, HyperHeadBranch and the heads being exactly the store's group
// of the documented name (every group reached once).
#include <gtest/gtest.h>

#include <map>
#include <string>

#include "simba/core/random.hpp"
#include "simba/rl/networks.hpp"
#include "simba/v2/categorical_cross_entropy.hpp"
#include "simba/v2/simbav2_networks.hpp"

namespace simba {
namespace v2_parameter_access_test {
namespace {

using M = Matrix<double>;

M random_matrix(Rng& rng, Index rows, Index cols) {
  M m(rows, cols);
  for (Index k = 0; k < m.size(); ++k) m(k) = uniform(rng, -1.0, 1.0);
  return m;
}

// Records which store group each accessor's view is, by data pointer and size.
class Coverage {
 public:
  explicit Coverage(const ParameterStore<double>& store) : store_(store) {}
  void reached(const std::string& name, const ConstMatrixMap<double>& view) {
    const auto id = store_.find(name);
    const ConstMatrixMap<double> group = store_.value(id);
    EXPECT_EQ(view.data(), group.data()) << name;
    EXPECT_EQ(view.rows(), group.rows()) << name;
    EXPECT_EQ(view.cols(), group.cols()) << name;
    ++count_[name];
  }
  void expect_every_group_once() const {
    EXPECT_EQ(count_.size(), store_.groups().size());
    for (const auto& g : store_.groups()) {
      const auto it = count_.find(g.name);
      EXPECT_TRUE(it != count_.end() && it->second == 1) << g.name;
    }
  }

 private:
  const ParameterStore<double>& store_;
  std::map<std::string, int> count_;
};

void walk(Coverage& c, const SimbaV2Encoder<double>& enc) {
  const std::string e = enc.name();
  c.reached(e + ".embed.dense.weight", enc.embed().dense().weight());
  c.reached(e + ".embed.scaler.value", enc.embed().scaler().value());
  for (Index b = 0; b < enc.num_blocks(); ++b) {
    const auto& block = enc.block(b);
    EXPECT_EQ(block.name(), e + ".block" + std::to_string(b));
    c.reached(block.name() + ".fc1.weight", block.fc1().weight());
    c.reached(block.name() + ".scaler.value", block.scaler().value());
    c.reached(block.name() + ".fc2.weight", block.fc2().weight());
    c.reached(block.name() + ".alpha.value", block.alpha().value());
  }
  EXPECT_THROW((void)enc.block(enc.num_blocks()), std::out_of_range);
}

void walk(Coverage& c, const HyperHeadBranch<double>& branch) {
  const std::string n = branch.name();
  c.reached(n + ".w1.weight", branch.w1().weight());
  c.reached(n + ".scaler.value", branch.scaler().value());
  c.reached(n + ".w2.weight", branch.w2().weight());
  c.reached(n + ".bias", branch.bias());
}

TEST(V2ParameterAccess, EveryCriticParameterIsReachedThroughItsSubLayer) {
  Rng rng(1);
  SimbaV2Critic<double> critic(3, 2, {8, 2, 4}, rng);
  Coverage c(critic.params());
  walk(c, critic.encoder());
  walk(c, critic.head().branch());
  c.expect_every_group_once();
}

TEST(V2ParameterAccess, EveryActorParameterIsReachedThroughItsSubLayer) {
  Rng rng(2);
  SimbaV2Actor<double> actor(3, 2, {8, 1, 4}, rng);
  Coverage c(actor.params());
  walk(c, actor.encoder());
  walk(c, actor.head().mean_branch());
  walk(c, actor.head().log_std_branch());
  c.expect_every_group_once();
}

// The logits are the head branch's output, and the log-probabilities their log-softmax, bit for
// bit.
TEST(V2ParameterAccess, CriticLogitsAreReadableAfterAForwardPass) {
  Rng rng(3);
  SimbaV2Critic<double> critic(3, 2, {8, 1, 4}, rng, CategoricalSupport{21, -3.0, 3.0});
  const M x = random_matrix(rng, 5, 4);
  const M log_p = critic.forward(x);
  ASSERT_EQ(critic.logits().rows(), 21);
  ASSERT_EQ(critic.logits().cols(), 4);
  EXPECT_EQ(critic.logits(), critic.head().branch().predict(critic.encoder().predict(x)));
  M lp, p;
  log_softmax_columns<double>(critic.logits(), lp, p);
  EXPECT_EQ(lp, log_p);
  EXPECT_EQ(p, critic.probs());
}

// log_std = min + (max - min) (1 + tanh(raw)) / 2 elementwise, and mean() is before tanh: the
// deterministic action is tanh(mean).
TEST(V2ParameterAccess, PolicyHeadsRawLogStdIsReadableAfterAForwardPass) {
  Rng rng(4);
  SimbaV2Actor<double> v2(3, 2, {8, 1, 4}, rng);
  const M obs = random_matrix(rng, 3, 5), noise = random_matrix(rng, 2, 5);
  v2.forward(obs, noise);
  const auto& h = v2.head();
  ASSERT_EQ(h.raw_log_std().rows(), 2);
  EXPECT_EQ(h.raw_log_std(), h.log_std_branch().predict(v2.encoder().predict(obs)));
  const M bounded = (-10.0 + 6.0 * (1.0 + h.raw_log_std().array().tanh())).matrix();
  EXPECT_LE((bounded - h.log_std()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LE((h.mean().array().tanh().matrix() - v2.deterministic(obs)).cwiseAbs().maxCoeff(),
            1e-14);

  Actor<double> simba(3, 2, NetworkConfig{"simba", 8, 1}, rng);
  simba.forward(obs, noise);
  const auto& s = simba.head();
  ASSERT_EQ(s.raw_log_std().cols(), 5);
  const M bounded_s = (-10.0 + 6.0 * (1.0 + s.raw_log_std().array().tanh())).matrix();
  EXPECT_LE((bounded_s - s.log_std()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LE((s.mean().array().tanh().matrix() - simba.deterministic(obs)).cwiseAbs().maxCoeff(),
            1e-14);
}

}  // namespace
}  // namespace v2_parameter_access_test
}  // namespace simba
