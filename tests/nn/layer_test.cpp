#include "simba/layers/layer.hpp"

#include <gtest/gtest.h>

#include <type_traits>
#include <utility>

#include "../../examples/scaled_tanh.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/layers/residual_block.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/layers/sequential.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/models/value_head.hpp"
#include "support/gradient_check.hpp"

namespace simba {
namespace layer_test {
namespace {

using example::ScaledTanh;
using testing::random_matrix;

// ---- The trait accepts every layer and composite, and refuses what misses a member. ----------

static_assert(is_layer_v<Linear<float>> && is_layer_v<ReLU<float>> && is_layer_v<LayerNorm<float>>);
static_assert(is_layer_v<RunningNorm<double>> && is_layer_v<ResidualBlock<double>>);
static_assert(is_layer_v<Sequential<float>> && is_layer_v<SimbaEncoder<float>>);
static_assert(is_layer_v<MlpEncoder<double>> && is_layer_v<ValueHead<double>>);
static_assert(is_layer_v<ScaledTanh<double>>);
// TanhGaussianHead's forward takes the noise too: a head, not a layer.
static_assert(!is_layer_v<TanhGaussianHead<float>>);
static_assert(!is_layer_v<int> && !is_layer_v<Matrix<float>>);

struct NoPredict {
  using scalar_type = double;
  const std::string& name() const;
  Index input_dim() const;
  Index output_dim() const;
  void reset_parameters(Rng&);
  const Matrix<double>& forward(const ConstMatrixRef<double>&);
  const Matrix<double>& backward(const ConstMatrixRef<double>&, GradMode);
};
struct PredictReturnsAReference : NoPredict {
  const Matrix<double>& predict(const ConstMatrixRef<double>&) const;  // must return a new matrix
};
struct Complete : NoPredict {
  Matrix<double> predict(const ConstMatrixRef<double>&) const;
};
struct BackwardWithoutMode : NoPredict {
  Matrix<double> predict(const ConstMatrixRef<double>&) const;
  const Matrix<double>& backward(const ConstMatrixRef<double>&);  // hides the one with a mode
};
static_assert(!is_layer_v<NoPredict>);
static_assert(!is_layer_v<PredictReturnsAReference>);
static_assert(is_layer_v<Complete>);
static_assert(!is_layer_v<BackwardWithoutMode>);

// ---- Ownership: a layer that views a store cannot be copied (a copy would alias the weights);
// every layer moves without throwing. ------------------------------------------------------------

template <typename T>
constexpr bool kViewOnly = !std::is_copy_constructible_v<T> && !std::is_copy_assignable_v<T> &&
                           std::is_nothrow_move_constructible_v<T>;
static_assert(kViewOnly<Linear<float>> && kViewOnly<LayerNorm<float>>);
static_assert(kViewOnly<ResidualBlock<float>> && kViewOnly<Sequential<float>>);
static_assert(kViewOnly<SimbaEncoder<float>> && kViewOnly<MlpEncoder<float>>);
static_assert(kViewOnly<ValueHead<double>> && kViewOnly<TanhGaussianHead<double>>);
static_assert(kViewOnly<ScaledTanh<double>>);
// Parameter-free layers hold no view: copying them is a deep copy and stays allowed.
static_assert(std::is_copy_constructible_v<ReLU<float>>);
static_assert(std::is_copy_constructible_v<RunningNorm<float>>);
static_assert(std::is_nothrow_move_constructible_v<RunningNorm<float>>);

// Before: a Linear kept the store's address, so moving the store (or a struct holding store and
// layer) left the layer pointing at the old object.
TEST(Layer, ViewsSurviveAMoveOfStoreAndLayer) {
  struct Owner {
    explicit Owner(Index in) : fc(store, "fc", in, 3), ln(store, "ln", 3) {
      store.allocate();
      Rng rng(4);
      fc.reset_parameters(rng);
      ln.reset_parameters(rng);
    }
    ParameterStore<double> store;
    Linear<double> fc;
    LayerNorm<double> ln;
  };
  Owner a(2);
  Rng rng(5);
  const Eigen::MatrixXd x = random_matrix(2, 4, rng);
  const Eigen::MatrixXd y = a.ln.predict(a.fc.predict(x));
  Owner b(std::move(a));
  EXPECT_EQ(b.ln.predict(b.fc.predict(x)), y);
  EXPECT_EQ(b.fc.weight().data(), b.store.values().data());
  b.store.zero_grad();
  b.fc.forward(x);
  b.fc.backward(Eigen::MatrixXd::Ones(3, 4));
  EXPECT_GT(b.store.grads().cwiseAbs().sum(), 0.0);  // gradients land in the owner's store
}

// ---- A user-defined layer: the concept's forward, predict and backward agree. -----------------

struct TanhFixture {
  TanhFixture() : layer(store, "act", 5) {
    store.allocate();
    Rng rng(3);
    layer.reset_parameters(rng);
    store.values() += 0.5 * random_matrix(store.size(), 1, rng);
  }
  ParameterStore<double> store;
  ScaledTanh<double> layer;
};

TEST(Layer, UserDefinedScaledTanhGradients) {
  TanhFixture f;
  Rng rng(11);
  const Eigen::MatrixXd x = random_matrix(5, 7, rng);
  const auto report = testing::check_layer_gradients(f.layer, &f.store, x, rng);
  EXPECT_LT(report.max_error(), 1e-7) << report.describe();
  EXPECT_EQ(report.params_checked, 5);
  const auto input_only =
      testing::check_layer_gradients(f.layer, &f.store, x, rng, GradMode::kInputOnly);
  EXPECT_LT(input_only.input_error, 1e-7) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_EQ(f.layer.predict(x), f.layer.forward(x));
  EXPECT_EQ(f.store.group(0).name, "act.scale");
}

TEST(Layer, UserDefinedLayerInASequentialByNamingItOnce) {
  ParameterStore<double> store;
  Sequential<double> net(store, "net");
  net.add<Linear<double>>("fc0", 3, 6);
  net.add<ScaledTanh<double>>("act0", 6);
  net.add<Linear<double>>("out", 6, 2);
  store.allocate();
  Rng rng(8);
  net.reset_parameters(rng);
  store.values() += 0.3 * random_matrix(store.size(), 1, rng);
  std::vector<std::string> names;
  for (const auto& g : store.groups()) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"net.fc0.weight", "net.fc0.bias", "net.act0.scale",
                                             "net.out.weight", "net.out.bias"}));
  const Eigen::MatrixXd x = random_matrix(3, 4, rng);
  const auto report = testing::check_layer_gradients(net, &store, x, rng);
  EXPECT_LT(report.max_error(), 1e-7) << report.describe();
}

}  // namespace
}  // namespace layer_test
}  // namespace simba
