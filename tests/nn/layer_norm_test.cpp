#include "simba/layers/layer_norm.hpp"

#include <gtest/gtest.h>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::LayerNorm<float>;
template class simba::LayerNorm<double>;

namespace simba {
namespace layer_norm_test {
namespace {

using testing::random_matrix;

struct LayerNormFixture {
  explicit LayerNormFixture(Index dim = 6, bool random_affine = true) : ln(store, "ln", dim) {
    store.allocate();
    Rng rng(1);
    ln.reset_parameters(rng);
    if (random_affine) {  // away from the identity affine map, so both parameters matter
      store.values() = random_matrix(store.size(), 1, rng);
      ln.scale().array() += 1.0;
    }
  }
  ParameterStore<double> store;
  LayerNorm<double> ln;
};

TEST(LayerNorm, DeclaresScaleOneAndBiasZero) {
  LayerNormFixture f(5, false);
  EXPECT_EQ(f.store.group(0).name, "ln.scale");
  EXPECT_EQ(f.store.group(1).name, "ln.bias");
  EXPECT_EQ(f.store.size(), 10);
  EXPECT_EQ(Eigen::VectorXd(f.ln.scale().col(0)), Eigen::VectorXd::Ones(5));
  EXPECT_EQ(Eigen::VectorXd(f.ln.bias().col(0)), Eigen::VectorXd::Zero(5));
}

TEST(LayerNorm, NormalisesEachColumnWithBiasedVariance) {
  LayerNormFixture f(8, false);
  Rng rng(2);
  Eigen::MatrixXd x = 3.0 * random_matrix(8, 5, rng);
  x.row(0).array() += 10.0;
  const Eigen::MatrixXd& y = f.ln.forward(x);
  for (Index j = 0; j < 5; ++j) {
    const double mean = x.col(j).mean();
    const double var = (x.col(j).array() - mean).square().mean();  // biased
    const Eigen::VectorXd expected = (x.col(j).array() - mean) / std::sqrt(var + 1e-6);
    EXPECT_LT((y.col(j) - expected).cwiseAbs().maxCoeff(), 1e-12) << "column " << j;
  }
}

TEST(LayerNorm, AppliesScaleAndBiasAndPredictAgrees) {
  LayerNormFixture f;
  LayerNormFixture plain(6, false);
  Rng rng(3);
  const Eigen::MatrixXd x = random_matrix(6, 4, rng);
  const Eigen::MatrixXd normalised = plain.ln.forward(x);
  const Eigen::MatrixXd expected =
      (normalised.array().colwise() * Eigen::ArrayXd(f.ln.scale().col(0))).colwise() +
      Eigen::ArrayXd(f.ln.bias().col(0));
  EXPECT_LT((f.ln.forward(x) - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.ln.predict(x) - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(LayerNorm, GradientsMatchFiniteDifferences) {
  LayerNormFixture f;
  Rng rng(4);
  const auto report = testing::check_layer_gradients(f.ln, &f.store, random_matrix(6, 4, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, 12);
}

TEST(LayerNorm, InputOnlyLeavesParameterGradientsUntouched) {
  LayerNormFixture f;
  Rng rng(5);
  const auto report = testing::check_layer_gradients(f.ln, &f.store, random_matrix(6, 4, rng), rng,
                                                     GradMode::kInputOnly);
  EXPECT_LE(report.input_error, 1e-6) << report.describe();
  EXPECT_TRUE(report.params_untouched);
}

TEST(LayerNorm, GradientsAccumulate) {
  LayerNormFixture f;
  Rng rng(6);
  EXPECT_LE(testing::accumulation_error(f.ln, f.store, random_matrix(6, 4, rng), rng), 1e-12);
}

TEST(LayerNorm, FloatIsStableForLargeOffsets) {
  // 1e4 + N(0, 1) in float: E[x^2] - mean^2 would lose every significant digit of the variance.
  ParameterStore<float> store;
  LayerNorm<float> ln(store, "ln", 256);
  store.allocate();
  Rng rng(7);
  ln.reset_parameters(rng);
  const Eigen::MatrixXd noise = random_matrix(256, 3, rng);
  const Eigen::MatrixXf x = (noise.array() + 1e4).cast<float>();
  const Eigen::MatrixXf y = ln.forward(x);
  for (Index j = 0; j < 3; ++j) {
    const Eigen::ArrayXd c = noise.col(j).array();
    const Eigen::ArrayXd expected = (c - c.mean()) / std::sqrt((c - c.mean()).square().mean());
    EXPECT_LT((y.col(j).cast<double>().array() - expected).abs().maxCoeff(), 5e-3);
  }
  const Eigen::MatrixXf dx = ln.backward(Eigen::MatrixXf::Ones(256, 3));
  EXPECT_LT(dx.cwiseAbs().maxCoeff(), 1e-3f);  // a constant shift of the output has no input grad
}

TEST(LayerNorm, FloatMatchesDouble) {
  LayerNormFixture f;
  ParameterStore<float> store;
  LayerNorm<float> ln(store, "ln", 6);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(8);
  const Eigen::MatrixXd x = random_matrix(6, 4, rng), dy = random_matrix(6, 4, rng);
  EXPECT_LT((ln.forward(x.cast<float>()).cast<double>() - f.ln.forward(x)).cwiseAbs().maxCoeff(),
            1e-5);
  f.store.zero_grad();
  EXPECT_LT(
      (ln.backward(dy.cast<float>()).cast<double>() - f.ln.backward(dy)).cwiseAbs().maxCoeff(),
      1e-4);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(LayerNorm, ShapeErrorsNameLayerAndShapes) {
  LayerNormFixture f;
  testing::expect_invalid_argument([&] { f.ln.forward(Eigen::MatrixXd::Zero(5, 2)); },
                                   {"LayerNorm 'ln'", "5x2", "6xB"});
  testing::expect_invalid_argument([&] { f.ln.predict(Eigen::MatrixXd::Zero(7, 1)); },
                                   {"LayerNorm 'ln'", "7x1", "6xB"});
  f.ln.forward(Eigen::MatrixXd::Zero(6, 3));
  testing::expect_invalid_argument([&] { f.ln.backward(Eigen::MatrixXd::Zero(6, 2)); },
                                   {"LayerNorm 'ln'", "6x2", "6x3"});
  ParameterStore<double> store;
  EXPECT_THROW(LayerNorm<double>(store, "bad", 0), std::invalid_argument);
  EXPECT_THROW(LayerNorm<double>(store, "bad_eps", 3, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace layer_norm_test
}  // namespace simba
