#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "simba/optim/adamw.hpp"
#include "simba/v2/simbav2_networks.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"

namespace simba {
namespace v2_simbav2_networks_test {
namespace {

using testing::random_matrix;

bool is_hyper_dense_weight(const std::string& group) {
  const std::string suffix = ".weight";
  return group.size() > suffix.size() &&
         group.compare(group.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// After an optimiser step: the values before the projection; then project() and check that every
// HyperDense row is back on the sphere (and had left it), while every other group (scalers,
// biases) is bit for bit what the optimiser left.
template <typename Net>
void project_and_check(Net& net, const std::string& where) {
  const Eigen::VectorXd stepped = net.params().values();
  net.project();
  const auto& store = net.params();
  double largest_drift = 0.0;
  for (const auto& g : store.groups()) {
    const Eigen::MatrixXd now = store.value(store.find(g.name));
    const Eigen::MatrixXd was =
        Eigen::Map<const Eigen::MatrixXd>(stepped.data() + g.offset, g.rows, g.cols);
    if (is_hyper_dense_weight(g.name)) {
      EXPECT_LT((now.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-14) << where << g.name;
      largest_drift =
          std::max(largest_drift, (was.rowwise().norm().array() - 1.0).abs().maxCoeff());
    } else {
      EXPECT_EQ(now, was) << where << ": project() changed " << g.name;
    }
  }
  EXPECT_GT(largest_drift, 1e-6) << where << ": the step left every weight row on the sphere";
}

TEST(SimbaV2Actor, WeightRowsStayOnTheSphereThroughAdamStepsAndProjection) {
  Rng rng(1);
  SimbaV2Actor<double> actor(/*obs_dim=*/3, /*act_dim=*/2, {8, 1, 2}, rng);
  for (const auto& g : actor.params().groups()) {  // the initialisation is already projected
    if (is_hyper_dense_weight(g.name)) {
      const Eigen::MatrixXd w = actor.params().value(actor.params().find(g.name));
      EXPECT_LT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-12) << g.name;
    }
  }
  AdamW<double> adam(actor.params(), AdamWConfig{1e-2, 0.9, 0.999, 1e-8, 0.0});
  const Eigen::VectorXd initial = actor.params().values();
  for (int step = 0; step < 4; ++step) {
    const Eigen::MatrixXd obs = random_matrix(3, 5, rng), noise = random_matrix(2, 5, rng);
    actor.params().zero_grad();
    actor.forward(obs, noise);
    actor.backward(random_matrix(2, 5, rng), random_matrix(1, 5, rng));
    adam.step();
    project_and_check(actor, "actor step " + std::to_string(step) + ": ");
  }
  // The scalers and biases did train (the projection only leaves them alone).
  for (const auto& g : actor.params().groups()) {
    if (!is_hyper_dense_weight(g.name)) {
      EXPECT_NE(Eigen::VectorXd(actor.params().values().segment(g.offset, g.size())),
                Eigen::VectorXd(initial.segment(g.offset, g.size())))
          << g.name;
    }
  }
}

TEST(SimbaV2Critic, WeightRowsStayOnTheSphereThroughAdamWStepsAndProjection) {
  Rng rng(2);
  SimbaV2Critic<double> critic(/*obs_dim=*/3, /*act_dim=*/1, {6, 2, 2}, rng,
                               CategoricalSupport{11, -5, 5});
  AdamW<double> adamw(critic.params(), AdamWConfig{1e-2, 0.9, 0.999, 1e-8, 1e-2});
  auto target = critic.clone();
  const Eigen::VectorXd target_values = target.params().values();
  for (int step = 0; step < 4; ++step) {
    const Eigen::MatrixXd x = random_matrix(4, 5, rng);
    // Cross-entropy against a random target distribution, plus a Q term.
    Eigen::MatrixXd p = random_matrix(11, 5, rng).array().exp();
    p = p.array().rowwise() / p.colwise().sum().array();
    critic.params().zero_grad();
    critic.forward(x);
    critic.backward(-p / 5.0, Eigen::MatrixXd::Constant(1, 5, 0.1));
    adamw.step();
    project_and_check(critic, "critic step " + std::to_string(step) + ": ");
  }
  // The target network is independent: neither the steps nor the projections touched it.
  EXPECT_EQ(target.params().values(), target_values);
  // Polyak-averaging a target moves its rows off the sphere; nothing re-projects it.
  target.params().polyak_update_from(critic.params(), 0.5);
  const Eigen::MatrixXd w = target.params().value(target.params().find("critic.head.w2.weight"));
  EXPECT_GT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-6);
}

TEST(SimbaV2Networks, ShapesAndPredictAgreeWithForward) {
  Rng rng(3);
  SimbaV2Actor<float> actor(5, 2, {16, 1, 4}, rng);
  SimbaV2Critic<float> critic(5, 2, {16, 2, 4}, rng);
  EXPECT_EQ(critic.atoms(), 101);
  const Eigen::MatrixXf obs = Eigen::MatrixXf::Random(5, 3), noise = Eigen::MatrixXf::Random(2, 3);
  const Eigen::MatrixXf action = actor.forward(obs, noise);
  EXPECT_EQ(action, actor.sample(obs, noise).action);
  EXPECT_EQ(actor.log_prob(), actor.sample(obs, noise).log_prob);
  EXPECT_EQ(actor.deterministic(obs).rows(), 2);
  Eigen::MatrixXf obs_action(7, 3);
  obs_action << obs, action;
  const Eigen::MatrixXf log_p = critic.forward(obs_action);
  EXPECT_EQ(log_p.rows(), 101);
  EXPECT_EQ(critic.predict(obs_action), log_p);
  EXPECT_EQ(critic.predict_q(obs_action), critic.q());
  // The actor's loss through the critic: input-only, the critic's gradients untouched.
  critic.params().zero_grad();
  const Eigen::MatrixXf d_input = critic.backward(
      Eigen::MatrixXf::Zero(101, 3), Eigen::MatrixXf::Ones(1, 3), GradMode::kInputOnly);
  EXPECT_EQ(d_input.rows(), 7);
  EXPECT_EQ(critic.params().grads().cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(d_input.cwiseAbs().maxCoeff(), 0.0f);
}

TEST(SimbaV2Networks, ProjectANetworkOfAnEncoder) {
  Rng rng(4);
  auto net = make_network<SimbaV2Encoder<double>>(rng, std::string("enc"), Index{3}, Index{4},
                                                  Index{1}, Index{2});
  net.params().values() += 0.5 * random_matrix(net.params().size(), 1, rng);
  project(net);
  for (const auto& g : net.params().groups()) {
    const Eigen::MatrixXd w = net.params().value(net.params().find(g.name));
    if (is_hyper_dense_weight(g.name)) {
      EXPECT_LT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-14) << g.name;
    }
  }
}

TEST(SimbaV2Networks, CloneIsIndependentAndMoves) {
  Rng rng(5);
  SimbaV2Actor<float> actor(3, 2, {8, 1, 4}, rng);
  SimbaV2Actor<float> copy = actor.clone();
  EXPECT_EQ(copy.params().values(), actor.params().values());
  copy.params().values().setZero();
  EXPECT_GT(actor.params().values().cwiseAbs().maxCoeff(), 0.0f);
  std::vector<SimbaV2Actor<float>> actors;
  actors.push_back(std::move(actor));
  const Eigen::MatrixXf obs = Eigen::MatrixXf::Ones(3, 2);
  EXPECT_TRUE(actors[0].deterministic(obs).allFinite());
}

// The networks' infer paths give their predicts' bits at two batch sizes (float, the agent's).
TEST(SimbaV2Networks, InferIsPredictBitForBit) {
  Rng rng(9);
  SimbaV2Actor<float> actor(5, 2, {16, 1, 4}, rng);
  SimbaV2Critic<float> critic(5, 2, {16, 2, 4}, rng);
  for (const Index batch : {1, 6, 1}) {
    const Matrix<float> obs = random_matrix(5, batch, rng).cast<float>();
    const Matrix<float> noise = random_matrix(2, batch, rng).cast<float>();
    const Matrix<float> obs_action = random_matrix(7, batch, rng).cast<float>();
    EXPECT_TRUE(testing::same_bits(actor.infer_deterministic(obs), actor.deterministic(obs)));
    const auto sample = actor.sample(obs, noise);
    EXPECT_TRUE(testing::same_bits(actor.infer_sample(obs, noise), sample.action));
    EXPECT_TRUE(testing::same_bits(actor.inferred_log_prob(), sample.log_prob));
    EXPECT_TRUE(testing::same_bits(critic.infer(obs_action), critic.predict(obs_action)));
    EXPECT_TRUE(testing::same_bits(critic.infer_q(obs_action), critic.predict_q(obs_action)));
  }
}

}  // namespace
}  // namespace v2_simbav2_networks_test
}  // namespace simba
