#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "simba/v2/hyper_embedder.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::HyperEmbedder<float>;
template class simba::HyperEmbedder<double>;

namespace simba {
namespace v2_hyper_embedder_test {
namespace {

using testing::random_matrix;

Eigen::MatrixXd normalize(const Eigen::MatrixXd& x) {
  Eigen::MatrixXd y = x;
  for (Index j = 0; j < x.cols(); ++j) y.col(j) /= std::max(x.col(j).norm(), 1e-8);
  return y;
}

struct Fixture {
  Fixture(Index in = 3, Index hidden = 6) : embed(store, "e", in, hidden) {
    store.allocate();
    Rng rng(1);
    embed.reset_parameters(rng);
  }
  ParameterStore<double> store;
  HyperEmbedder<double> embed;
};

TEST(HyperEmbedder, GroupsAndInit) {
  Fixture f(3, 6);
  std::vector<std::string> names;
  for (const auto& g : f.store.groups()) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"e.dense.weight", "e.scaler.value"}));
  EXPECT_EQ(f.store.group(0).rows, 6);
  EXPECT_EQ(f.store.group(0).cols, 4);  // input_dim + 1: the shift feature
  const Eigen::MatrixXd w = f.store.value(0);
  EXPECT_LT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-12);
  EXPECT_EQ(f.store.value(1), Eigen::MatrixXd::Constant(6, 1, std::sqrt(2.0 / 6.0)));
  EXPECT_EQ(f.embed.scaler().factor(), 1.0);
}

TEST(HyperEmbedder, ForwardMatchesTheReferenceFormulas) {
  Fixture f(3, 6);
  Rng rng(2);
  f.store.values() += 0.3 * random_matrix(f.store.size(), 1, rng);
  const Eigen::MatrixXd x = 2.0 * random_matrix(3, 5, rng);
  Eigen::MatrixXd shifted(4, 5);
  shifted.topRows(3) = x;
  shifted.row(3).setConstant(3.0);
  const Eigen::MatrixXd h = f.store.value(0) * normalize(shifted);
  const Eigen::MatrixXd s =
      (h.array().colwise() * Eigen::ArrayXd(f.store.value(1).col(0))).matrix();
  const Eigen::MatrixXd expected = normalize(s);  // the scaler's factor is 1
  const Eigen::MatrixXd z = f.embed.forward(x);
  EXPECT_LT((z - expected).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((z.colwise().norm().array() - 1.0).abs().maxCoeff(), 1e-14);
  EXPECT_EQ(f.embed.predict(x), z);
  // A zero observation still has a direction: the shift's.
  EXPECT_NEAR(f.embed.forward(Eigen::MatrixXd::Zero(3, 1)).norm(), 1.0, 1e-14);
}

TEST(HyperEmbedder, GradientsMatchFiniteDifferences) {
  Fixture f(3, 5);
  Rng rng(3);
  f.store.values() += 0.3 * random_matrix(f.store.size(), 1, rng);
  const auto report =
      testing::check_layer_gradients(f.embed, &f.store, random_matrix(3, 4, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, f.store.size());
  const auto input_only = testing::check_layer_gradients(
      f.embed, &f.store, random_matrix(3, 4, rng), rng, GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_LE(testing::accumulation_error(f.embed, f.store, random_matrix(3, 4, rng), rng), 1e-12);
}

TEST(HyperEmbedder, ErrorsNameLayerAndShapes) {
  Fixture f(3, 6);
  testing::expect_invalid_argument([&] { f.embed.forward(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"HyperEmbedder 'e'", "4x2", "3xB"});
  testing::expect_invalid_argument([&] { f.embed.predict(Eigen::MatrixXd::Zero(2, 2)); },
                                   {"HyperEmbedder 'e'", "2x2", "3xB"});
  f.embed.forward(Eigen::MatrixXd::Zero(3, 2));
  testing::expect_invalid_argument([&] { f.embed.backward(Eigen::MatrixXd::Zero(6, 3)); },
                                   {"HyperEmbedder 'e'", "6x3", "6x2"});
  ParameterStore<float> store;
  testing::expect_invalid_argument([&] { HyperEmbedder<float>(store, "x", 0, 4); },
                                   {"HyperEmbedder 'x'", "input dimension"});
  testing::expect_invalid_argument([&] { HyperEmbedder<float>(store, "y", 2, 0); },
                                   {"HyperEmbedder 'y'", "hidden"});
}

TEST(HyperEmbedder, FloatMatchesDouble) {
  Fixture f(3, 6);
  ParameterStore<float> store;
  HyperEmbedder<float> embed(store, "e", 3, 6);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(4);
  const Eigen::MatrixXd x = random_matrix(3, 4, rng), dz = random_matrix(6, 4, rng);
  EXPECT_LT(
      (embed.forward(x.cast<float>()).cast<double>() - f.embed.forward(x)).cwiseAbs().maxCoeff(),
      1e-5);
  f.store.zero_grad();
  EXPECT_LT((embed.backward(dz.cast<float>()).cast<double>() - f.embed.backward(dz))
                .cwiseAbs()
                .maxCoeff(),
            1e-4);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-4);
}

// infer() (layers/layer.hpp): predict's bits at two batch sizes, forward's caches untouched; and
// forward's output is predict's too (the maths is written once, evaluate()).
TEST(HyperEmbedder, InferIsPredictBitForBit) {
  Fixture f(3, 6);
  Rng rng(9);
  testing::expect_infer_matches_predict(f.embed, rng);
  ParameterStore<float> store;
  HyperEmbedder<float> embed(store, "e", 5, 8);
  store.allocate();
  embed.reset_parameters(rng);
  testing::expect_infer_matches_predict(embed, rng);
  const Matrix<float> x = random_matrix(5, 4, rng).cast<float>();
  EXPECT_TRUE(testing::same_bits(embed.forward(x), embed.predict(x)));
}

}  // namespace
}  // namespace v2_hyper_embedder_test
}  // namespace simba
