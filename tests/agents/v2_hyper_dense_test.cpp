#include <gtest/gtest.h>

#include "simba/v2/hyper_dense.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::HyperDense<float>;
template class simba::HyperDense<double>;

namespace simba {
namespace v2_hyper_dense_test {
namespace {

using testing::random_matrix;

struct Fixture {
  Fixture(Index in, Index out) : layer(store, "d", in, out) {
    store.allocate();
    Rng rng(1);
    layer.reset_parameters(rng);
  }
  ParameterStore<double> store;
  HyperDense<double> layer;
};

Eigen::VectorXd row_norms(const Eigen::MatrixXd& w) { return w.rowwise().norm(); }

TEST(HyperDense, OneWeightGroupWithoutBias) {
  Fixture f(5, 3);
  ASSERT_EQ(f.store.groups().size(), 1u);
  EXPECT_EQ(f.store.group(0).name, "d.weight");
  EXPECT_EQ(f.store.group(0).rows, 3);
  EXPECT_EQ(f.store.group(0).cols, 5);
  Rng rng(2);
  const Eigen::MatrixXd x = random_matrix(5, 4, rng);
  EXPECT_LT((f.layer.forward(x) - f.store.value(0) * x).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(f.layer.predict(x), f.layer.forward(x));
}

TEST(HyperDense, InitIsOrthogonalWithUnitRows) {
  // out <= in: the orthogonal rows are orthonormal already, the normalisation keeps them.
  Fixture wide(8, 3);
  const Eigen::MatrixXd w = wide.store.value(0);
  EXPECT_LT((w * w.transpose() - Eigen::MatrixXd::Identity(3, 3)).cwiseAbs().maxCoeff(), 1e-12);
  // out > in: orthonormal columns, then every row scaled to unit norm (so the columns lose it).
  Fixture tall(3, 8);
  const Eigen::MatrixXd t = tall.store.value(0);
  EXPECT_LT((row_norms(t).array() - 1.0).abs().maxCoeff(), 1e-12);
  ParameterStore<double> store;
  HyperDense<double> raw(store, "d", 3, 8);
  store.allocate();
  Rng rng(1);
  auto v = store.value(0);
  init_orthogonal(v, rng, 1.0);  // the same draw as tall's reset_parameters
  const Eigen::MatrixXd q = store.value(0);
  EXPECT_LT((q.transpose() * q - Eigen::MatrixXd::Identity(3, 3)).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::MatrixXd expected = q.array().colwise() / row_norms(q).array();
  EXPECT_LT((t - expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(HyperDense, ProjectNormalisesEveryRowAndKeepsDirections) {
  Fixture f(4, 6);
  Rng rng(3);
  f.store.values() = 2.5 * random_matrix(f.store.size(), 1, rng);
  const Eigen::MatrixXd before = f.store.value(0);
  f.layer.project();
  const Eigen::MatrixXd after = f.store.value(0);
  EXPECT_LT((row_norms(after).array() - 1.0).abs().maxCoeff(), 1e-14);
  for (Index r = 0; r < 6; ++r)
    EXPECT_LT((after.row(r) * before.row(r).norm() - before.row(r)).cwiseAbs().maxCoeff(), 1e-13);
  // A zero row stays zero (the 1e-8 floor) instead of becoming NaN.
  f.store.value(0).row(2).setZero();
  f.layer.project();
  EXPECT_EQ(f.store.value(0).row(2).cwiseAbs().maxCoeff(), 0.0);
}

TEST(HyperDense, GradientsMatchFiniteDifferences) {
  Fixture f(5, 7);
  Rng rng(4);
  const auto report =
      testing::check_layer_gradients(f.layer, &f.store, random_matrix(5, 3, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, 35);
  const auto input_only = testing::check_layer_gradients(
      f.layer, &f.store, random_matrix(5, 3, rng), rng, GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_LE(testing::accumulation_error(f.layer, f.store, random_matrix(5, 3, rng), rng), 1e-12);
}

TEST(HyperDense, ShapeErrorsNameLayerAndShapes) {
  Fixture f(5, 3);
  testing::expect_invalid_argument([&] { f.layer.forward(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"HyperDense 'd'", "4x2", "5xB"});
  testing::expect_invalid_argument([&] { f.layer.predict(Eigen::MatrixXd::Zero(6, 2)); },
                                   {"HyperDense 'd'", "6x2", "5xB"});
  f.layer.forward(Eigen::MatrixXd::Zero(5, 2));
  testing::expect_invalid_argument([&] { f.layer.backward(Eigen::MatrixXd::Zero(3, 1)); },
                                   {"HyperDense 'd'", "3x1", "3x2"});
  ParameterStore<float> store;
  testing::expect_invalid_argument([&] { HyperDense<float>(store, "e", 0, 3); },
                                   {"HyperDense 'e'", "positive"});
}

TEST(HyperDense, FloatMatchesDouble) {
  Fixture f(5, 3);
  ParameterStore<float> store;
  HyperDense<float> layer(store, "d", 5, 3);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(5);
  const Eigen::MatrixXd x = random_matrix(5, 4, rng), dy = random_matrix(3, 4, rng);
  EXPECT_LT(
      (layer.forward(x.cast<float>()).cast<double>() - f.layer.forward(x)).cwiseAbs().maxCoeff(),
      1e-5);
  f.store.zero_grad();
  EXPECT_LT((layer.backward(dy.cast<float>()).cast<double>() - f.layer.backward(dy))
                .cwiseAbs()
                .maxCoeff(),
            1e-5);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-5);
}

// infer() (layers/layer.hpp): predict's bits at two batch sizes, forward's caches untouched.
TEST(HyperDense, InferIsPredictBitForBit) {
  Fixture f(5, 3);
  Rng rng(9);
  testing::expect_infer_matches_predict(f.layer, rng);
  ParameterStore<float> store;
  HyperDense<float> layer(store, "d", 5, 7);
  store.allocate();
  layer.reset_parameters(rng);
  testing::expect_infer_matches_predict(layer, rng);
}

}  // namespace
}  // namespace v2_hyper_dense_test
}  // namespace simba
