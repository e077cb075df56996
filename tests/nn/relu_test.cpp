#include "simba/layers/relu.hpp"

#include <gtest/gtest.h>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::ReLU<float>;
template class simba::ReLU<double>;

namespace simba {
namespace relu_test {
namespace {

using testing::random_matrix;

// Standard normal entries pushed at least 0.1 away from the kink, so central differences with a
// small step never straddle it.
Eigen::MatrixXd away_from_zero(Index rows, Index cols, Rng& rng) {
  const Eigen::MatrixXd n = random_matrix(rows, cols, rng);
  return n.array().sign() * (n.array().abs() + 0.1);
}

TEST(ReLU, ForwardAndBackwardValues) {
  ReLU<double> relu("r", 3);
  Eigen::MatrixXd x(3, 2);
  x << -1, 2, 0.5, -0.25, 0, 3;
  Eigen::MatrixXd expected(3, 2);
  expected << 0, 2, 0.5, 0, 0, 3;
  EXPECT_EQ(relu.forward(x), expected);
  EXPECT_EQ(relu.predict(x), expected);
  Eigen::MatrixXd dy(3, 2);
  dy << 10, 20, 30, 40, 50, 60;
  Eigen::MatrixXd dx(3, 2);
  dx << 0, 20, 30, 0, 0, 60;  // the subgradient at 0 is 0
  EXPECT_EQ(relu.backward(dy), dx);
}

TEST(ReLU, GradientsMatchFiniteDifferences) {
  ReLU<double> relu("relu", 6);
  Rng rng(1);
  const auto report = testing::check_layer_gradients(relu, nullptr, away_from_zero(6, 4, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.input_checked, 24);
}

TEST(ReLU, ShapeErrorsNameLayerAndShapes) {
  ReLU<double> relu("act", 4);
  testing::expect_invalid_argument([&] { relu.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"ReLU 'act'", "3x2", "4xB"});
  relu.forward(Eigen::MatrixXd::Zero(4, 5));
  testing::expect_invalid_argument([&] { relu.backward(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"ReLU 'act'", "4x2", "4x5"});
  EXPECT_THROW(ReLU<double>("relu", 0), std::invalid_argument);
}

TEST(ReLU, FloatRuns) {
  ReLU<float> relu("relu", 3);
  Rng rng(2);
  const Eigen::MatrixXf x = away_from_zero(3, 4, rng).cast<float>();
  EXPECT_EQ(relu.forward(x), x.cwiseMax(0.0f));
  const Eigen::MatrixXf dy = Eigen::MatrixXf::Ones(3, 4);
  EXPECT_EQ(relu.backward(dy), (x.array() > 0.0f).cast<float>().matrix());
}

}  // namespace
}  // namespace relu_test
}  // namespace simba
