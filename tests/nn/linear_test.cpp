#include "simba/layers/linear.hpp"

#include <gtest/gtest.h>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::Linear<float>;
template class simba::Linear<double>;

namespace simba {
namespace linear_test {
namespace {

using testing::check_layer_gradients;
using testing::random_matrix;

struct LinearFixture {
  explicit LinearFixture(Index in = 5, Index out = 4) : linear(store, "fc", in, out) {
    store.allocate();
    Rng rng(1);
    linear.reset_parameters(rng);
    auto bias = linear.bias();
    fill_standard_normal(bias, rng);  // non-zero, so forward's use of the bias is checked
  }
  ParameterStore<double> store;
  Linear<double> linear;
};

TEST(Linear, DeclaresWeightAndBiasGroups) {
  LinearFixture f;
  ASSERT_EQ(f.store.groups().size(), 2u);
  EXPECT_EQ(f.store.group(0).name, "fc.weight");
  EXPECT_EQ(f.store.group(0).rows, 4);
  EXPECT_EQ(f.store.group(0).cols, 5);
  EXPECT_EQ(f.store.group(1).name, "fc.bias");
  EXPECT_EQ(f.store.group(1).rows, 4);
  EXPECT_EQ(f.store.group(1).cols, 1);
}

TEST(Linear, ForwardIsAffineMapAndPredictAgrees) {
  LinearFixture f;
  Rng rng(2);
  const Eigen::MatrixXd x = random_matrix(5, 3, rng);
  const Eigen::MatrixXd expected =
      (f.linear.weight() * x).colwise() + Eigen::VectorXd(f.linear.bias().col(0));
  EXPECT_LT((f.linear.forward(x) - expected).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((f.linear.predict(x) - expected).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(Linear, ResetGivesZeroBiasAndOrthogonalWeight) {
  LinearFixture f(6, 3);
  Rng rng(3);
  f.linear.reset_parameters(rng);
  EXPECT_EQ(f.linear.bias().cwiseAbs().maxCoeff(), 0.0);
  const Eigen::MatrixXd w = f.linear.weight();
  EXPECT_LT((w * w.transpose() - Eigen::MatrixXd::Identity(3, 3)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Linear, GradientsMatchFiniteDifferences) {
  LinearFixture f;
  Rng rng(4);
  const auto report = check_layer_gradients(f.linear, &f.store, random_matrix(5, 3, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, f.store.size());
}

TEST(Linear, InputOnlyLeavesParameterGradientsUntouched) {
  LinearFixture f;
  Rng rng(5);
  const auto report = check_layer_gradients(f.linear, &f.store, random_matrix(5, 3, rng), rng,
                                            GradMode::kInputOnly);
  EXPECT_LE(report.input_error, 1e-6) << report.describe();
  EXPECT_TRUE(report.params_untouched);
}

TEST(Linear, GradientsAccumulate) {
  LinearFixture f;
  Rng rng(6);
  EXPECT_LE(testing::accumulation_error(f.linear, f.store, random_matrix(5, 3, rng), rng), 1e-12);
}

TEST(Linear, ShapeErrorsNameLayerAndShapes) {
  LinearFixture f;
  testing::expect_invalid_argument([&] { f.linear.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"Linear 'fc'", "3x2", "5xB"});
  testing::expect_invalid_argument([&] { f.linear.predict(Eigen::MatrixXd::Zero(6, 2)); },
                                   {"Linear 'fc'", "6x2", "5xB"});
  f.linear.forward(Eigen::MatrixXd::Zero(5, 3));
  testing::expect_invalid_argument([&] { f.linear.backward(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"Linear 'fc'", "4x2", "4x3"});
  ParameterStore<double> store;
  EXPECT_THROW(Linear<double>(store, "bad", 0, 3), std::invalid_argument);
}

TEST(Linear, FloatMatchesDouble) {
  LinearFixture f;
  ParameterStore<float> store;
  Linear<float> linear(store, "fc", 5, 4);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(7);
  const Eigen::MatrixXd x = random_matrix(5, 3, rng), dy = random_matrix(4, 3, rng);
  const Eigen::MatrixXf y = linear.forward(x.cast<float>());
  EXPECT_LT((y.cast<double>() - f.linear.forward(x)).cwiseAbs().maxCoeff(), 1e-5);
  const Eigen::MatrixXf dx = linear.backward(dy.cast<float>());
  f.store.zero_grad();
  EXPECT_LT((dx.cast<double>() - f.linear.backward(dy)).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-5);
}

}  // namespace
}  // namespace linear_test
}  // namespace simba
