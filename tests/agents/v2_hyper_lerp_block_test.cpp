#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "simba/v2/hyper_lerp_block.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::HyperLerpBlock<float>;
template class simba::HyperLerpBlock<double>;

namespace simba {
namespace v2_hyper_lerp_block_test {
namespace {

using testing::random_matrix;

Eigen::MatrixXd normalize(const Eigen::MatrixXd& x) {
  Eigen::MatrixXd y = x;
  for (Index j = 0; j < x.cols(); ++j) y.col(j) /= std::max(x.col(j).norm(), 1e-8);
  return y;
}

Eigen::MatrixXd scale_rows(const Eigen::MatrixXd& x, const Eigen::MatrixXd& s, double factor) {
  return (x.array().colwise() * (factor * Eigen::ArrayXd(s.col(0)))).matrix();
}

struct Fixture {
  Fixture(Index dim = 4, Index blocks = 2, Index expansion = 3)
      : block(store, "b", dim, blocks, expansion) {
    store.allocate();
    Rng rng(1);
    block.reset_parameters(rng);
  }
  ParameterStore<double> store;
  HyperLerpBlock<double> block;
};

TEST(HyperLerpBlock, GroupsAndInit) {
  Fixture f(8, 3, 4);
  std::vector<std::string> names;
  for (const auto& g : f.store.groups()) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"b.fc1.weight", "b.scaler.value", "b.fc2.weight",
                                             "b.alpha.value"}));
  EXPECT_EQ(f.store.group(0).rows, 32);
  EXPECT_EQ(f.store.group(0).cols, 8);
  EXPECT_EQ(f.store.group(2).rows, 8);
  EXPECT_EQ(f.store.group(2).cols, 32);
  for (const Index id : {0, 2}) {
    const Eigen::MatrixXd w = f.store.value(id);
    EXPECT_LT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-12);
  }
  // The first scaler: init = scale = sqrt(2 / dim) / sqrt(expansion).
  const double s = std::sqrt(2.0 / 8.0) / 2.0;
  EXPECT_EQ(f.store.value(1), Eigen::MatrixXd::Constant(32, 1, s));
  // alpha: init 1 / (L + 1), scale 1 / sqrt(dim): stored 1 / sqrt(8), factor sqrt(8) / 4.
  EXPECT_EQ(f.store.value(3), Eigen::MatrixXd::Constant(8, 1, 1.0 / std::sqrt(8.0)));
}

TEST(HyperLerpBlock, ForwardMatchesTheReferenceFormulas) {
  const Index dim = 4, blocks = 2, e = 3;
  Fixture f(dim, blocks, e);
  Rng rng(2);
  f.store.values() += 0.3 * random_matrix(f.store.size(), 1, rng);
  const Eigen::MatrixXd z = normalize(random_matrix(dim, 5, rng));
  const auto& s = f.store;
  const double scaler_factor = 1.0;  // init == scale
  const double alpha_factor = (1.0 / 3.0) / (1.0 / std::sqrt(4.0));
  const Eigen::MatrixXd u =
      (scale_rows(s.value(0) * z, s.value(1), scaler_factor).array().max(0.0) + 1e-8).matrix();
  const Eigen::MatrixXd v = normalize(s.value(2) * u);
  const Eigen::MatrixXd expected = normalize(z + scale_rows(v - z, s.value(3), alpha_factor));
  const Eigen::MatrixXd y = f.block.forward(z);
  EXPECT_LT((y - expected).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((y.colwise().norm().array() - 1.0).abs().maxCoeff(), 1e-14);
  EXPECT_EQ(f.block.predict(z), y);
}

TEST(HyperLerpBlock, GradientsMatchFiniteDifferences) {
  Fixture f(4, 2, 3);
  Rng rng(3);
  f.store.values() += 0.3 * random_matrix(f.store.size(), 1, rng);
  const auto report =
      testing::check_layer_gradients(f.block, &f.store, random_matrix(4, 3, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, f.store.size());
  const auto input_only = testing::check_layer_gradients(
      f.block, &f.store, random_matrix(4, 3, rng), rng, GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_LE(testing::accumulation_error(f.block, f.store, random_matrix(4, 3, rng), rng), 1e-12);
}

TEST(HyperLerpBlock, ErrorsNameLayerAndShapes) {
  Fixture f(4, 2, 3);
  testing::expect_invalid_argument([&] { f.block.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"HyperLerpBlock 'b'", "3x2", "4xB"});
  testing::expect_invalid_argument([&] { f.block.predict(Eigen::MatrixXd::Zero(5, 2)); },
                                   {"HyperLerpBlock 'b'", "5x2", "4xB"});
  f.block.forward(Eigen::MatrixXd::Ones(4, 2));
  testing::expect_invalid_argument([&] { f.block.backward(Eigen::MatrixXd::Zero(4, 1)); },
                                   {"HyperLerpBlock 'b'", "4x1", "4x2"});
  ParameterStore<float> store;
  testing::expect_invalid_argument([&] { HyperLerpBlock<float>(store, "x", 4, 0); },
                                   {"HyperLerpBlock 'x'", "blocks"});
  testing::expect_invalid_argument([&] { HyperLerpBlock<float>(store, "y", 0, 1); },
                                   {"HyperLerpBlock 'y'", "dimension"});
}

TEST(HyperLerpBlock, FloatMatchesDouble) {
  Fixture f(4, 2, 3);
  ParameterStore<float> store;
  HyperLerpBlock<float> block(store, "b", 4, 2, 3);
  store.allocate();
  Rng rng(4);
  f.store.values() += 0.3 * random_matrix(f.store.size(), 1, rng);
  store.values() = f.store.values().cast<float>();
  const Eigen::MatrixXd z = normalize(random_matrix(4, 3, rng)), dy = random_matrix(4, 3, rng);
  EXPECT_LT(
      (block.forward(z.cast<float>()).cast<double>() - f.block.forward(z)).cwiseAbs().maxCoeff(),
      1e-5);
  f.store.zero_grad();
  EXPECT_LT((block.backward(dy.cast<float>()).cast<double>() - f.block.backward(dy))
                .cwiseAbs()
                .maxCoeff(),
            1e-4);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-4);
}

// infer() (layers/layer.hpp): predict's bits at two batch sizes, forward's caches untouched; and
// forward's output is predict's too (the maths is written once, evaluate()).
TEST(HyperLerpBlock, InferIsPredictBitForBit) {
  Fixture f;
  Rng rng(9);
  testing::expect_infer_matches_predict(f.block, rng);
  ParameterStore<float> store;
  HyperLerpBlock<float> block(store, "b", 8, 1, 4);
  store.allocate();
  block.reset_parameters(rng);
  store.values() += 0.1f * random_matrix(store.size(), 1, rng).cast<float>();
  testing::expect_infer_matches_predict(block, rng);
  const Matrix<float> z = random_matrix(8, 4, rng).cast<float>();
  EXPECT_TRUE(testing::same_bits(block.forward(z), block.predict(z)));
}

}  // namespace
}  // namespace v2_hyper_lerp_block_test
}  // namespace simba
