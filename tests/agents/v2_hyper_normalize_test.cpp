#include <gtest/gtest.h>

#include "simba/v2/hyper_normalize.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::HyperNormalize<float>;
template class simba::HyperNormalize<double>;

namespace simba {
namespace v2_hyper_normalize_test {
namespace {

using testing::random_matrix;

TEST(HyperNormalize, ColumnsGoToTheUnitSphere) {
  HyperNormalize<double> n("n", 5);
  Rng rng(1);
  const Eigen::MatrixXd x = 3.0 * random_matrix(5, 4, rng);
  const Eigen::MatrixXd y = n.forward(x);
  for (Index j = 0; j < 4; ++j) {
    EXPECT_NEAR(y.col(j).norm(), 1.0, 1e-15);
    EXPECT_LT((y.col(j) * x.col(j).norm() - x.col(j)).cwiseAbs().maxCoeff(), 1e-14);
  }
  EXPECT_EQ(n.predict(x), y);
}

TEST(HyperNormalize, TinyColumnsAreScaledByTheFloor) {
  // ||x|| <= 1e-8: n(x) = x / 1e-8, a linear map, so dX = dY / 1e-8; a zero column stays zero.
  HyperNormalize<double> n("n", 3);
  Eigen::MatrixXd x(3, 2);
  x.col(0) << 1e-9, -2e-9, 3e-9;
  x.col(1).setZero();
  const Eigen::MatrixXd y = n.forward(x);
  EXPECT_LT((y.col(0) - x.col(0) * 1e8).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(y.col(1).cwiseAbs().maxCoeff(), 0.0);
  Eigen::MatrixXd dy(3, 2);
  dy << 1, 2, 3, 4, 5, 6;
  EXPECT_LT((n.backward(dy) - dy * 1e8).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(HyperNormalize, GradientsMatchFiniteDifferences) {
  HyperNormalize<double> n("n", 6);
  Rng rng(2);
  const auto report = testing::check_layer_gradients(n, nullptr, random_matrix(6, 5, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  const auto input_only = testing::check_layer_gradients(n, nullptr, random_matrix(6, 5, rng), rng,
                                                         GradMode::kInputOnly);
  EXPECT_LE(input_only.max_error(), 1e-6) << input_only.describe();
}

TEST(HyperNormalize, ShapeErrorsNameLayerAndShapes) {
  HyperNormalize<double> n("n", 4);
  testing::expect_invalid_argument([&] { n.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"HyperNormalize 'n'", "3x2", "4xB"});
  testing::expect_invalid_argument([&] { n.predict(Eigen::MatrixXd::Zero(5, 2)); },
                                   {"HyperNormalize 'n'", "5x2", "4xB"});
  n.forward(Eigen::MatrixXd::Ones(4, 2));
  testing::expect_invalid_argument([&] { n.backward(Eigen::MatrixXd::Zero(4, 3)); },
                                   {"HyperNormalize 'n'", "4x3", "4x2"});
  testing::expect_invalid_argument([] { HyperNormalize<float>("m", 0); },
                                   {"HyperNormalize 'm'", "positive"});
}

TEST(HyperNormalize, FloatMatchesDouble) {
  HyperNormalize<double> nd("n", 4);
  HyperNormalize<float> nf("n", 4);
  Rng rng(3);
  const Eigen::MatrixXd x = random_matrix(4, 3, rng), dy = random_matrix(4, 3, rng);
  EXPECT_LT((nf.forward(x.cast<float>()).cast<double>() - nd.forward(x)).cwiseAbs().maxCoeff(),
            1e-6);
  EXPECT_LT((nf.backward(dy.cast<float>()).cast<double>() - nd.backward(dy)).cwiseAbs().maxCoeff(),
            1e-5);
}

// infer() (layers/layer.hpp): predict's bits at two batch sizes, forward's caches untouched.
TEST(HyperNormalize, InferIsPredictBitForBit) {
  HyperNormalize<double> nd("n", 6);
  HyperNormalize<float> nf("n", 6);
  Rng rng(9);
  testing::expect_infer_matches_predict(nd, rng);
  testing::expect_infer_matches_predict(nf, rng);
}

}  // namespace
}  // namespace v2_hyper_normalize_test
}  // namespace simba
