#include "simba/models/mlp_encoder.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::MlpEncoder<float>;
template class simba::MlpEncoder<double>;

namespace simba {
namespace mlp_encoder_test {
namespace {

using testing::random_matrix;

struct MlpFixture {
  explicit MlpFixture(Index layers = 2) : encoder(store, "mlp", 5, 6, layers) {
    store.allocate();
    Rng rng(1);
    encoder.reset_parameters(rng);
    store.values() += 0.1 * random_matrix(store.size(), 1, rng);  // non-zero biases
  }
  ParameterStore<double> store;
  MlpEncoder<double> encoder;
};

TEST(MlpEncoder, GroupsAndOrthogonalInitWithGainSqrt2) {
  ParameterStore<double> store;
  MlpEncoder<double> encoder(store, "mlp", 5, 16, 3);
  store.allocate();
  Rng rng(2);
  encoder.reset_parameters(rng);
  std::vector<std::string> names;
  for (const auto& g : store.groups()) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"mlp.fc0.weight", "mlp.fc0.bias", "mlp.fc1.weight",
                                             "mlp.fc1.bias", "mlp.fc2.weight", "mlp.fc2.bias"}));
  const Eigen::MatrixXd w0 = store.value(0);  // 16 x 5, tall: W^T W = 2 I
  EXPECT_LT((w0.transpose() * w0 - 2.0 * Eigen::MatrixXd::Identity(5, 5)).cwiseAbs().maxCoeff(),
            1e-10);
  const Eigen::MatrixXd w1 = store.value(2);  // square
  EXPECT_LT((w1.transpose() * w1 - 2.0 * Eigen::MatrixXd::Identity(16, 16)).cwiseAbs().maxCoeff(),
            1e-10);
  EXPECT_EQ(store.value(1).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(encoder.num_layers(), 3);
  EXPECT_EQ(encoder.output_dim(), 16);
}

TEST(MlpEncoder, ComputesStackedLinearRelu) {
  MlpFixture f;
  Rng rng(3);
  const Eigen::MatrixXd x = random_matrix(5, 4, rng);
  Eigen::MatrixXd h = x;
  for (const int l : {0, 1})
    h = ((f.store.value(2 * l) * h).colwise() + Eigen::VectorXd(f.store.value(2 * l + 1).col(0)))
            .cwiseMax(0.0);
  EXPECT_LT((f.encoder.forward(x) - h).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.encoder.predict(x) - h).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(MlpEncoder, GradientsMatchFiniteDifferences) {
  for (const Index layers : {1, 3}) {
    MlpFixture f(layers);
    Rng rng(4);
    const auto report =
        testing::check_layer_gradients(f.encoder, &f.store, random_matrix(5, 3, rng), rng);
    EXPECT_LE(report.max_error(), 1e-6) << layers << " layers: " << report.describe();
    EXPECT_EQ(report.params_checked, f.store.size());
  }
}

TEST(MlpEncoder, InputOnlyLeavesParameterGradientsUntouched) {
  MlpFixture f;
  Rng rng(5);
  const auto report = testing::check_layer_gradients(f.encoder, &f.store, random_matrix(5, 3, rng),
                                                     rng, GradMode::kInputOnly);
  EXPECT_LE(report.input_error, 1e-6) << report.describe();
  EXPECT_TRUE(report.params_untouched);
}

TEST(MlpEncoder, GradientsAccumulate) {
  MlpFixture f;
  Rng rng(6);
  EXPECT_LE(testing::accumulation_error(f.encoder, f.store, random_matrix(5, 3, rng), rng), 1e-12);
}

TEST(MlpEncoder, ChosenAtRunTimeThroughTheEncoderInterface) {
  ParameterStore<double> store;
  std::unique_ptr<Encoder<double>> encoder =
      std::make_unique<MlpEncoder<double>>(store, "m", 3, 4, 2);
  store.allocate();
  Rng rng(7);
  encoder->reset_parameters(rng);
  const Eigen::MatrixXd x = random_matrix(3, 2, rng);
  EXPECT_EQ(encoder->forward(x).rows(), 4);
  EXPECT_EQ(encoder->backward(Eigen::MatrixXd::Ones(4, 2)).rows(), 3);
  EXPECT_LT((encoder->predict(x) - encoder->forward(x)).cwiseAbs().maxCoeff(), 1e-12);
}

// An encoder written against the interface before infer() existed still compiles, and the default
// infer() gives predict()'s bits.
class TwiceTheInput final : public Encoder<double> {
 public:
  const std::string& name() const override { return name_; }
  Index input_dim() const override { return 3; }
  Index output_dim() const override { return 3; }
  void reset_parameters(Rng&) override {}
  const Matrix<double>& forward(const ConstMatrixRef<double>& x) override {
    y_ = 2 * x;
    return y_;
  }
  Matrix<double> predict(const ConstMatrixRef<double>& x) const override { return 2 * x; }

 private:
  const Matrix<double>& backward_impl(const ConstMatrixRef<double>& dy, GradMode) override {
    dx_ = 2 * dy;
    return dx_;
  }
  std::string name_ = "twice";
  Matrix<double> y_, dx_;
};

TEST(MlpEncoder, DefaultInferOfAUserEncoderIsItsPredict) {
  TwiceTheInput twice;
  Encoder<double>& encoder = twice;
  Rng rng(3);
  const Eigen::MatrixXd x = random_matrix(3, 4, rng);
  EXPECT_EQ(encoder.infer(x), encoder.predict(x));
}

TEST(MlpEncoder, ShapeErrorsNameLayerAndShapes) {
  MlpFixture f;
  testing::expect_invalid_argument([&] { f.encoder.forward(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"MlpEncoder 'mlp'", "4x2", "5xB"});
  testing::expect_invalid_argument([&] { f.encoder.predict(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"MlpEncoder 'mlp'", "4x2", "5xB"});
  f.encoder.forward(Eigen::MatrixXd::Zero(5, 3));
  testing::expect_invalid_argument([&] { f.encoder.backward(Eigen::MatrixXd::Zero(6, 1)); },
                                   {"MlpEncoder 'mlp'", "6x1", "6x3"});
  ParameterStore<double> store;
  EXPECT_THROW(MlpEncoder<double>(store, "bad", 3, 4, 0), std::invalid_argument);
}

TEST(MlpEncoder, FloatMatchesDouble) {
  MlpFixture f;
  ParameterStore<float> store;
  MlpEncoder<float> encoder(store, "mlp", 5, 6, 2);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(8);
  const Eigen::MatrixXd x = random_matrix(5, 3, rng), dy = random_matrix(6, 3, rng);
  EXPECT_LT((encoder.forward(x.cast<float>()).cast<double>() - f.encoder.forward(x))
                .cwiseAbs()
                .maxCoeff(),
            1e-5);
  f.store.zero_grad();
  EXPECT_LT((encoder.backward(dy.cast<float>()).cast<double>() - f.encoder.backward(dy))
                .cwiseAbs()
                .maxCoeff(),
            1e-5);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-5);
}

}  // namespace
}  // namespace mlp_encoder_test
}  // namespace simba
