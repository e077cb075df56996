#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "simba/v2/hyper_head_branch.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::HyperHeadBranch<float>;
template class simba::HyperHeadBranch<double>;

namespace simba {
namespace v2_hyper_head_branch_test {
namespace {

using testing::random_matrix;

struct Fixture {
  Fixture() : branch(store, "h", 4, 5, 3) {
    store.allocate();
    Rng rng(1);
    branch.reset_parameters(rng);
  }
  ParameterStore<double> store;
  HyperHeadBranch<double> branch;
};

TEST(HyperHeadBranch, GroupsInitAndForward) {
  Fixture f;
  std::vector<std::string> names;
  for (const auto& g : f.store.groups()) names.push_back(g.name);
  EXPECT_EQ(names,
            (std::vector<std::string>{"h.w1.weight", "h.scaler.value", "h.w2.weight", "h.bias"}));
  EXPECT_EQ(f.store.value(1), Eigen::MatrixXd::Ones(5, 1));  // init = scale = 1
  EXPECT_EQ(f.store.value(3), Eigen::MatrixXd::Zero(3, 1));
  for (const Index id : {0, 2}) {
    const Eigen::MatrixXd w = f.store.value(id);
    EXPECT_LT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-12);
  }
  Rng rng(2);
  f.store.values() += 0.3 * random_matrix(f.store.size(), 1, rng);
  const Eigen::MatrixXd z = random_matrix(4, 3, rng);
  const auto& s = f.store;
  const Eigen::MatrixXd h = (s.value(0) * z).array().colwise() * Eigen::ArrayXd(s.value(1).col(0));
  const Eigen::MatrixXd expected = (s.value(2) * h).colwise() + Eigen::VectorXd(s.value(3).col(0));
  const Eigen::MatrixXd y = f.branch.forward(z);
  EXPECT_LT((y - expected).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(f.branch.predict(z), y);
}

TEST(HyperHeadBranch, GradientsMatchFiniteDifferences) {
  Fixture f;
  Rng rng(3);
  f.store.values() += 0.3 * random_matrix(f.store.size(), 1, rng);
  const auto report =
      testing::check_layer_gradients(f.branch, &f.store, random_matrix(4, 3, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, f.store.size());
  const auto input_only = testing::check_layer_gradients(
      f.branch, &f.store, random_matrix(4, 3, rng), rng, GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_LE(testing::accumulation_error(f.branch, f.store, random_matrix(4, 3, rng), rng), 1e-12);
}

TEST(HyperHeadBranch, ProjectLeavesScalerAndBiasAlone) {
  Fixture f;
  Rng rng(4);
  f.store.values() += 0.5 * random_matrix(f.store.size(), 1, rng);
  const Eigen::MatrixXd scaler = f.store.value(1), bias = f.store.value(3);
  f.branch.project();
  EXPECT_EQ(f.store.value(1), scaler);
  EXPECT_EQ(f.store.value(3), bias);
  for (const Index id : {0, 2}) {
    const Eigen::MatrixXd w = f.store.value(id);
    EXPECT_LT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-14);
  }
}

TEST(HyperHeadBranch, ShapeErrorsNameLayerAndShapes) {
  Fixture f;
  testing::expect_invalid_argument([&] { f.branch.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"HyperHeadBranch 'h'", "3x2", "4xB"});
  testing::expect_invalid_argument([&] { f.branch.predict(Eigen::MatrixXd::Zero(5, 2)); },
                                   {"HyperHeadBranch 'h'", "5x2", "4xB"});
  f.branch.forward(Eigen::MatrixXd::Zero(4, 2));
  testing::expect_invalid_argument([&] { f.branch.backward(Eigen::MatrixXd::Zero(3, 1)); },
                                   {"HyperHeadBranch 'h'", "3x1", "3x2"});
}

// infer() (layers/layer.hpp): predict's bits at two batch sizes, forward's caches untouched; and
// forward's output is predict's too (the maths is written once, evaluate()).
TEST(HyperHeadBranch, InferIsPredictBitForBit) {
  Fixture f;
  Rng rng(9);
  testing::expect_infer_matches_predict(f.branch, rng);
  ParameterStore<float> store;
  HyperHeadBranch<float> branch(store, "h", 6, 6, 2);
  store.allocate();
  branch.reset_parameters(rng);
  store.values() += 0.1f * random_matrix(store.size(), 1, rng).cast<float>();
  testing::expect_infer_matches_predict(branch, rng);
  const Matrix<float> z = random_matrix(6, 4, rng).cast<float>();
  EXPECT_TRUE(testing::same_bits(branch.forward(z), branch.predict(z)));
}

}  // namespace
}  // namespace v2_hyper_head_branch_test
}  // namespace simba
