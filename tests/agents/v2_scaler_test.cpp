#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "simba/v2/scaler.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::Scaler<float>;
template class simba::Scaler<double>;

namespace simba {
namespace v2_scaler_test {
namespace {

using testing::random_matrix;

TEST(Scaler, StoresScaleAndAppliesInit) {
  ParameterStore<double> store;
  Scaler<double> s(store, "s", 4, /*init=*/0.5, /*scale=*/0.125);
  store.allocate();
  Rng rng(1);
  s.reset_parameters(rng);
  EXPECT_EQ(store.group(0).name, "s.value");
  EXPECT_EQ(store.value(0), Eigen::MatrixXd::Constant(4, 1, 0.125));  // stored: scale
  EXPECT_EQ(s.factor(), 4.0);                                         // init / scale
  const Eigen::MatrixXd x = random_matrix(4, 3, rng);
  EXPECT_LT((s.forward(x) - 0.5 * x).cwiseAbs().maxCoeff(), 1e-15);  // effective gain: init
  store.value(0)(1, 0) = 0.25;                                       // y = s * (init / scale) * x
  const Eigen::MatrixXd y = s.forward(x);
  EXPECT_LT((y.row(1) - 0.25 * 4.0 * x.row(1)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(s.predict(x), y);
}

TEST(Scaler, GradientsMatchFiniteDifferences) {
  ParameterStore<double> store;
  Scaler<double> s(store, "s", 5, 0.3, 0.7);
  store.allocate();
  Rng rng(2);
  store.values() = random_matrix(5, 1, rng);
  const auto report = testing::check_layer_gradients(s, &store, random_matrix(5, 4, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  const auto input_only = testing::check_layer_gradients(s, &store, random_matrix(5, 4, rng), rng,
                                                         GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_LE(testing::accumulation_error(s, store, random_matrix(5, 4, rng), rng), 1e-12);
}

TEST(Scaler, ScaleSetsTheEffectiveLearningRate) {
  // One unit of gradient step on s moves the gain by init / scale.
  ParameterStore<double> store;
  Scaler<double> s(store, "s", 1, 2.0, 0.5);
  store.allocate();
  Rng rng(3);
  s.reset_parameters(rng);
  const Eigen::MatrixXd x = Eigen::MatrixXd::Ones(1, 1);
  const double before = s.forward(x)(0, 0);
  store.value(0)(0, 0) += 0.1;
  EXPECT_NEAR(s.forward(x)(0, 0) - before, 0.1 * 4.0, 1e-14);
}

TEST(Scaler, ErrorsNameLayerAndShapes) {
  ParameterStore<double> store;
  Scaler<double> s(store, "s", 4, 1.0, 1.0);
  store.allocate();
  testing::expect_invalid_argument([&] { s.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"Scaler 's'", "3x2", "4xB"});
  testing::expect_invalid_argument([&] { s.predict(Eigen::MatrixXd::Zero(5, 1)); },
                                   {"Scaler 's'", "5x1", "4xB"});
  s.forward(Eigen::MatrixXd::Zero(4, 2));
  testing::expect_invalid_argument([&] { s.backward(Eigen::MatrixXd::Zero(4, 1)); },
                                   {"Scaler 's'", "4x1", "4x2"});
  ParameterStore<float> other;
  testing::expect_invalid_argument([&] { Scaler<float>(other, "a", 2, 1.0, 0.0); },
                                   {"Scaler 'a'", "scale"});
  testing::expect_invalid_argument(
      [&] { Scaler<float>(other, "b", 2, std::numeric_limits<double>::quiet_NaN(), 1.0); },
      {"Scaler 'b'", "init"});
  testing::expect_invalid_argument([&] { Scaler<float>(other, "c", 0, 1.0, 1.0); },
                                   {"Scaler 'c'", "dimension"});
}

TEST(Scaler, FloatMatchesDouble) {
  ParameterStore<double> sd;
  Scaler<double> d(sd, "s", 3, 0.2, 0.9);
  ParameterStore<float> sf;
  Scaler<float> f(sf, "s", 3, 0.2, 0.9);
  sd.allocate();
  sf.allocate();
  Rng rng(4);
  sd.values() = random_matrix(3, 1, rng);
  sf.values() = sd.values().cast<float>();
  const Eigen::MatrixXd x = random_matrix(3, 4, rng), dy = random_matrix(3, 4, rng);
  EXPECT_LT((f.forward(x.cast<float>()).cast<double>() - d.forward(x)).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((f.backward(dy.cast<float>()).cast<double>() - d.backward(dy)).cwiseAbs().maxCoeff(),
            1e-6);
  EXPECT_LT((sf.grads().cast<double>() - sd.grads()).cwiseAbs().maxCoeff(), 1e-5);
}

// infer() (layers/layer.hpp): predict's bits at two batch sizes, forward's caches untouched.
TEST(Scaler, InferIsPredictBitForBit) {
  ParameterStore<float> store;
  Scaler<float> s(store, "s", 5, 0.3, 0.7);
  store.allocate();
  Rng rng(9);
  s.reset_parameters(rng);
  store.values() += 0.2f * random_matrix(store.size(), 1, rng).cast<float>();
  testing::expect_infer_matches_predict(s, rng);
}

}  // namespace
}  // namespace v2_scaler_test
}  // namespace simba
