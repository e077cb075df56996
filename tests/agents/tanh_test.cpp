#include "simba/layers/tanh.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "simba/layers/linear.hpp"
#include "simba/layers/sequential.hpp"
#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::Tanh<float>;
template class simba::Tanh<double>;

namespace simba {
namespace tanh_test {
namespace {

using testing::random_matrix;

TEST(Tanh, ForwardAndBackwardValues) {
  Tanh<double> tanh_layer("t", 2);
  Eigen::MatrixXd x(2, 2);
  x << 0.0, 1.0, -2.0, 30.0;
  const Eigen::MatrixXd y = tanh_layer.forward(x);
  EXPECT_EQ(y, Eigen::MatrixXd(x.array().tanh()));
  EXPECT_EQ(tanh_layer.predict(x), y);
  EXPECT_EQ(tanh_layer.infer(x), y);
  Eigen::MatrixXd dy(2, 2);
  dy << 1.0, 2.0, 3.0, 4.0;
  const Eigen::MatrixXd dx = tanh_layer.backward(dy);
  EXPECT_EQ(dx(0, 0), 1.0);  // tanh'(0) = 1
  EXPECT_NEAR(dx(0, 1), 2.0 * (1 - std::tanh(1.0) * std::tanh(1.0)), 1e-15);
  EXPECT_EQ(dx(1, 1), 0.0);  // saturated: tanh(30) rounds to 1
}

TEST(Tanh, GradientsMatchFiniteDifferences) {
  Tanh<double> tanh_layer("tanh", 5);
  Rng rng(1);
  const auto report =
      testing::check_layer_gradients(tanh_layer, nullptr, 2.0 * random_matrix(5, 4, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.input_checked, 20);
}

TEST(Tanh, ComposesInASequentialAfterALinear) {
  ParameterStore<double> store;
  Sequential<double> net(store, "pi");
  net.add<Linear<double>>("fc", 4, 3);
  net.add<Tanh<double>>("tanh", 3);
  store.allocate();
  Rng rng(2);
  net.reset_parameters(rng);
  const auto report = testing::check_layer_gradients(net, &store, random_matrix(4, 3, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
}

TEST(Tanh, ShapeErrorsNameLayerAndShapes) {
  Tanh<double> tanh_layer("act", 4);
  testing::expect_invalid_argument([&] { tanh_layer.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"Tanh 'act'", "3x2", "4xB"});
  tanh_layer.forward(Eigen::MatrixXd::Zero(4, 5));
  testing::expect_invalid_argument([&] { tanh_layer.backward(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"Tanh 'act'", "4x2", "4x5"});
  EXPECT_THROW(Tanh<double>("tanh", 0), std::invalid_argument);
}

}  // namespace
}  // namespace tanh_test
}  // namespace simba
