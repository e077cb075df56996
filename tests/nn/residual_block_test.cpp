#include "simba/layers/residual_block.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::ResidualBlock<float>;
template class simba::ResidualBlock<double>;

namespace simba {
namespace residual_block_test {
namespace {

using testing::random_matrix;

struct Variant {
  bool pre_layer_norm;
  bool residual;
};
const std::vector<Variant> kVariants = {{true, true}, {false, true}, {true, false}, {false, false}};

struct BlockFixture {
  explicit BlockFixture(Variant v = {true, true}, Index dim = 4, Index expansion = 3)
      : block(store, "b", dim, expansion, v.pre_layer_norm, v.residual) {
    store.allocate();
    Rng rng(1);
    block.reset_parameters(rng);
    // Random biases and LayerNorm affine, so every parameter's use is checked.
    for (const auto& g : store.groups())
      if (g.name.find("bias") != std::string::npos || g.name.find("scale") != std::string::npos) {
        auto v = store.value(store.find(g.name));
        v += 0.5 * random_matrix(v.rows(), v.cols(), rng);
      }
  }
  ParameterStore<double> store;
  ResidualBlock<double> block;
};

TEST(ResidualBlock, GroupsAndShapes) {
  BlockFixture f({true, true}, 4, 3);
  std::vector<std::string> names;
  for (const auto& g : f.store.groups()) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"b.ln.scale", "b.ln.bias", "b.fc1.weight",
                                             "b.fc1.bias", "b.fc2.weight", "b.fc2.bias"}));
  EXPECT_EQ(f.store.group(2).rows, 12);
  EXPECT_EQ(f.store.group(2).cols, 4);
  EXPECT_EQ(f.store.group(4).rows, 4);
  EXPECT_EQ(f.store.group(4).cols, 12);
  EXPECT_EQ(f.block.hidden_dim(), 12);

  BlockFixture no_ln({false, true});
  EXPECT_EQ(no_ln.store.groups().size(), 4u);
  EXPECT_EQ(no_ln.store.group(0).name, "b.fc1.weight");
  EXPECT_FALSE(no_ln.block.pre_layer_norm());
}

TEST(ResidualBlock, InitIsTruncatedHeNormalWithZeroBiases) {
  ParameterStore<double> store;
  ResidualBlock<double> block(store, "b", 64);  // expansion 4: fc1 64 -> 256, fc2 256 -> 64
  store.allocate();
  Rng rng(2);
  block.reset_parameters(rng);
  for (const auto& [name, fan_in] :
       {std::pair<std::string, double>{"b.fc1.weight", 64.0}, {"b.fc2.weight", 256.0}}) {
    const Eigen::MatrixXd w = store.value(store.find(name));
    const double target = std::sqrt(2.0 / fan_in);
    EXPECT_NEAR(std::sqrt(w.array().square().mean()) / target, 1.0, 0.03) << name;
    EXPECT_LE(w.cwiseAbs().maxCoeff(), 2.0 * target / kTruncatedNormalStd) << name;
  }
  for (const char* name : {"b.fc1.bias", "b.fc2.bias", "b.ln.bias"})
    EXPECT_EQ(store.value(store.find(name)).cwiseAbs().maxCoeff(), 0.0) << name;
  EXPECT_EQ(store.value(store.find("b.ln.scale")), Eigen::MatrixXd::Ones(64, 1));
}

TEST(ResidualBlock, ComputesItsFormulaInEveryVariant) {
  for (const auto& v : kVariants) {
    BlockFixture f(v);
    Rng rng(3);
    const Eigen::MatrixXd x = random_matrix(4, 5, rng);
    const auto& s = f.store;
    Eigen::MatrixXd u = x;
    if (v.pre_layer_norm) {
      const Eigen::ArrayXd gamma = s.value(s.find("b.ln.scale")).col(0);
      const Eigen::ArrayXd beta = s.value(s.find("b.ln.bias")).col(0);
      for (Index j = 0; j < x.cols(); ++j) {
        const Eigen::ArrayXd c = x.col(j).array() - x.col(j).mean();
        u.col(j) = (c / std::sqrt(c.square().mean() + 1e-6) * gamma + beta).matrix();
      }
    }
    const Eigen::MatrixXd h = ((s.value(s.find("b.fc1.weight")) * u).colwise() +
                               Eigen::VectorXd(s.value(s.find("b.fc1.bias")).col(0)))
                                  .cwiseMax(0.0);
    Eigen::MatrixXd expected = (s.value(s.find("b.fc2.weight")) * h).colwise() +
                               Eigen::VectorXd(s.value(s.find("b.fc2.bias")).col(0));
    if (v.residual) expected += x;
    EXPECT_LT((f.block.forward(x) - expected).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((f.block.predict(x) - expected).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(ResidualBlock, GradientsMatchFiniteDifferencesInEveryVariant) {
  for (const auto& v : kVariants) {
    BlockFixture f(v);
    Rng rng(4);
    const auto report =
        testing::check_layer_gradients(f.block, &f.store, random_matrix(4, 3, rng), rng);
    EXPECT_LE(report.max_error(), 1e-6)
        << "pre_ln " << v.pre_layer_norm << " residual " << v.residual << ": " << report.describe();
    EXPECT_EQ(report.params_checked, f.store.size());
  }
}

TEST(ResidualBlock, InputOnlyLeavesParameterGradientsUntouched) {
  for (const auto& v : kVariants) {
    BlockFixture f(v);
    Rng rng(5);
    const auto report = testing::check_layer_gradients(f.block, &f.store, random_matrix(4, 3, rng),
                                                       rng, GradMode::kInputOnly);
    EXPECT_LE(report.input_error, 1e-6) << report.describe();
    EXPECT_TRUE(report.params_untouched);
  }
}

TEST(ResidualBlock, GradientsAccumulate) {
  BlockFixture f;
  Rng rng(6);
  EXPECT_LE(testing::accumulation_error(f.block, f.store, random_matrix(4, 3, rng), rng), 1e-12);
}

TEST(ResidualBlock, ShapeErrorsNameLayerAndShapes) {
  BlockFixture f;
  testing::expect_invalid_argument([&] { f.block.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"ResidualBlock 'b'", "3x2", "4xB"});
  testing::expect_invalid_argument([&] { f.block.predict(Eigen::MatrixXd::Zero(5, 2)); },
                                   {"ResidualBlock 'b'", "5x2", "4xB"});
  f.block.forward(Eigen::MatrixXd::Zero(4, 3));
  testing::expect_invalid_argument([&] { f.block.backward(Eigen::MatrixXd::Zero(4, 1)); },
                                   {"ResidualBlock 'b'", "4x1", "4x3"});
  ParameterStore<double> store;
  EXPECT_THROW(ResidualBlock<double>(store, "bad", 4, 0), std::invalid_argument);
  EXPECT_THROW(ResidualBlock<double>(store, "bad", 0), std::invalid_argument);
}

TEST(ResidualBlock, FloatMatchesDouble) {
  BlockFixture f;
  ParameterStore<float> store;
  ResidualBlock<float> block(store, "b", 4, 3);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(7);
  const Eigen::MatrixXd x = random_matrix(4, 3, rng), dy = random_matrix(4, 3, rng);
  EXPECT_LT(
      (block.forward(x.cast<float>()).cast<double>() - f.block.forward(x)).cwiseAbs().maxCoeff(),
      1e-4);
  f.store.zero_grad();
  EXPECT_LT((block.backward(dy.cast<float>()).cast<double>() - f.block.backward(dy))
                .cwiseAbs()
                .maxCoeff(),
            1e-4);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-4);
}

// Issue 9: `dim * expansion` overflowed (signed overflow) for dim near INT64_MAX, and 2^31-wide
// blocks ended in std::bad_alloc; both are refused naming the block and the limit, and nothing is
// declared.
TEST(ResidualBlock, RefusesWidthsPastTheParameterLimit) {
  const std::string limit = std::to_string(kMaxParameters);
  ParameterStore<double> store;
  testing::expect_invalid_argument(
      [&] { ResidualBlock<double>(store, "b", std::numeric_limits<Index>::max(), 4); },
      {"ResidualBlock 'b'", "expansion", limit});
  testing::expect_invalid_argument([&] { ResidualBlock<double>(store, "c", Index{1} << 31); },
                                   {"ResidualBlock 'c'", limit});
  testing::expect_invalid_argument([&] { ResidualBlock<double>(store, "d", Index{1} << 30, 4); },
                                   {"ResidualBlock 'd'", limit});
  // Within the hidden-width bound but past the store's: fc1's weight is refused by name.
  testing::expect_invalid_argument([&] { ResidualBlock<double>(store, "e", Index{1} << 16, 4); },
                                   {"'e.fc1.weight'", limit});
  EXPECT_TRUE(store.groups().size() <= 2u);  // at most e.ln's two groups
}

}  // namespace
}  // namespace residual_block_test
}  // namespace simba
