#include "simba/models/simba_encoder.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::SimbaEncoder<float>;
template class simba::SimbaEncoder<double>;

namespace simba {
namespace simba_encoder_test {
namespace {

using testing::random_matrix;

// Small enough for a quick finite-difference check of every parameter: 5 -> 4, 2 blocks of 4 -> 8.
struct EncoderFixture {
  explicit EncoderFixture(SimbaEncoderOptions options = {2}, Index blocks = 2)
      : encoder(store, "enc", 5, 4, blocks, options) {
    store.allocate();
    Rng rng(1);
    encoder.reset_parameters(rng);
    store.values() += 0.2 * random_matrix(store.size(), 1, rng);  // biases, LN affine non-trivial
  }
  ParameterStore<double> store;
  SimbaEncoder<double> encoder;
};

std::vector<SimbaEncoderOptions> ablations() {
  std::vector<SimbaEncoderOptions> all;
  for (const bool pre : {true, false})
    for (const bool post : {true, false})
      for (const bool residual : {true, false}) all.push_back({2, pre, post, residual});
  return all;
}

std::string describe(const SimbaEncoderOptions& o) {
  return "pre_ln " + std::to_string(o.pre_layer_norm) + " post_ln " +
         std::to_string(o.post_layer_norm) + " residual " + std::to_string(o.residual);
}

TEST(SimbaEncoder, GroupNamesInOrder) {
  EncoderFixture f;
  std::vector<std::string> names;
  for (const auto& g : f.store.groups()) names.push_back(g.name);
  const std::vector<std::string> expected = {"enc.embed.weight",      "enc.embed.bias",
                                             "enc.block0.ln.scale",   "enc.block0.ln.bias",
                                             "enc.block0.fc1.weight", "enc.block0.fc1.bias",
                                             "enc.block0.fc2.weight", "enc.block0.fc2.bias",
                                             "enc.block1.ln.scale",   "enc.block1.ln.bias",
                                             "enc.block1.fc1.weight", "enc.block1.fc1.bias",
                                             "enc.block1.fc2.weight", "enc.block1.fc2.bias",
                                             "enc.ln.scale",          "enc.ln.bias"};
  EXPECT_EQ(names, expected);
  EXPECT_EQ(f.encoder.input_dim(), 5);
  EXPECT_EQ(f.encoder.output_dim(), 4);
  EXPECT_EQ(f.encoder.num_blocks(), 2);
}

TEST(SimbaEncoder, PaperSizes) {
  // REFERENCE.md: actor h=128, L=1 on Pendulum (3 observations) and critic h=512, L=2 (3 + 1
  // inputs). Heads excluded: the actor head adds 2 x 129, the critic head 513.
  ParameterStore<float> actor, critic;
  SimbaEncoder<float> a(actor, "actor", 3, 128, 1);
  SimbaEncoder<float> c(critic, "critic", 4, 512, 2);
  EXPECT_EQ(actor.size(), (3 * 128 + 128) + 2 * 128 + (128 * 512 + 512) + (512 * 128 + 128) + 256);
  EXPECT_EQ(actor.size(), 132736);
  EXPECT_EQ(critic.size(), 4205056);
}

TEST(SimbaEncoder, InitialisationFollowsTheReference) {
  ParameterStore<double> store;
  SimbaEncoder<double> encoder(store, "enc", 6, 32, 1);
  store.allocate();
  Rng rng(2);
  encoder.reset_parameters(rng);
  const Eigen::MatrixXd embed = store.value(store.find("enc.embed.weight"));  // 32 x 6, tall
  EXPECT_LT((embed.transpose() * embed - Eigen::MatrixXd::Identity(6, 6)).cwiseAbs().maxCoeff(),
            1e-10);
  const Eigen::MatrixXd fc1 = store.value(store.find("enc.block0.fc1.weight"));
  EXPECT_LE(fc1.cwiseAbs().maxCoeff(), 2.0 * std::sqrt(2.0 / 32) / kTruncatedNormalStd);
  EXPECT_GT((fc1.transpose() * fc1 - Eigen::MatrixXd::Identity(32, 32)).cwiseAbs().maxCoeff(),
            0.1);  // not orthogonal
  for (const auto& g : store.groups()) {
    const Eigen::MatrixXd v = store.value(store.find(g.name));
    if (g.name.find("bias") != std::string::npos) {
      EXPECT_EQ(v.cwiseAbs().maxCoeff(), 0.0) << g.name;
    } else if (g.name.find("scale") != std::string::npos) {
      EXPECT_EQ(v.minCoeff(), 1.0) << g.name;
      EXPECT_EQ(v.maxCoeff(), 1.0) << g.name;
    }
  }
  // Seeded: the same seed gives the same parameters, another seed different ones.
  ParameterStore<double> again;
  SimbaEncoder<double> encoder2(again, "enc", 6, 32, 1);
  again.allocate();
  Rng same(2), other(3);
  encoder2.reset_parameters(same);
  EXPECT_EQ(again.values(), store.values());
  encoder2.reset_parameters(other);
  EXPECT_NE(again.values(), store.values());
}

TEST(SimbaEncoder, PostLayerNormOutputIsNormalised) {
  ParameterStore<double> store;
  SimbaEncoder<double> encoder(store, "enc", 3, 16, 2);
  store.allocate();
  Rng rng(3);
  encoder.reset_parameters(rng);
  const Eigen::MatrixXd z = encoder.forward(10.0 * random_matrix(3, 8, rng));
  for (Index j = 0; j < z.cols(); ++j) {
    EXPECT_NEAR(z.col(j).mean(), 0.0, 1e-10);
    EXPECT_NEAR((z.col(j).array() - z.col(j).mean()).square().mean(), 1.0, 1e-4);
  }
}

TEST(SimbaEncoder, GradientsMatchFiniteDifferencesWithEveryAblation) {
  for (const auto& options : ablations()) {
    EncoderFixture f(options);
    Rng rng(4);
    const auto report =
        testing::check_layer_gradients(f.encoder, &f.store, random_matrix(5, 3, rng), rng);
    EXPECT_LE(report.max_error(), 1e-6) << describe(options) << ": " << report.describe();
    EXPECT_EQ(report.params_checked, f.store.size());
  }
}

TEST(SimbaEncoder, ZeroBlocks) {
  EncoderFixture f({2}, 0);
  EXPECT_EQ(f.store.groups().size(), 4u);  // embed and final LayerNorm
  Rng rng(5);
  const auto report =
      testing::check_layer_gradients(f.encoder, &f.store, random_matrix(5, 3, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EncoderFixture bare({2, true, false, true}, 0);  // only the embedding
  const auto bare_report =
      testing::check_layer_gradients(bare.encoder, &bare.store, random_matrix(5, 3, rng), rng);
  EXPECT_LE(bare_report.max_error(), 1e-6) << bare_report.describe();
}

TEST(SimbaEncoder, InputOnlyLeavesParameterGradientsUntouched) {
  EncoderFixture f;
  Rng rng(6);
  const auto report = testing::check_layer_gradients(f.encoder, &f.store, random_matrix(5, 3, rng),
                                                     rng, GradMode::kInputOnly);
  EXPECT_LE(report.input_error, 1e-6) << report.describe();
  EXPECT_TRUE(report.params_untouched);
}

TEST(SimbaEncoder, GradientsAccumulate) {
  EncoderFixture f;
  Rng rng(7);
  EXPECT_LE(testing::accumulation_error(f.encoder, f.store, random_matrix(5, 3, rng), rng), 1e-12);
}

TEST(SimbaEncoder, WorksThroughTheEncoderInterface) {
  EncoderFixture f;
  Encoder<double>& base = f.encoder;
  Rng rng(8);
  const Eigen::MatrixXd x = random_matrix(5, 3, rng);
  const Eigen::MatrixXd y = base.forward(x);
  EXPECT_LT((base.predict(x) - y).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::MatrixXd dy = random_matrix(4, 3, rng);
  f.store.zero_grad();
  const Eigen::MatrixXd dx = base.backward(dy);
  const Eigen::VectorXd grads = f.store.grads();
  f.store.zero_grad();
  f.encoder.forward(x);
  EXPECT_EQ(f.encoder.backward(dy, GradMode::kParamsAndInput), dx);
  EXPECT_EQ(f.store.grads(), grads);
  EXPECT_EQ(base.input_dim(), 5);
  EXPECT_EQ(base.output_dim(), 4);
}

TEST(SimbaEncoder, ShapeErrorsNameLayerAndShapes) {
  EncoderFixture f;
  testing::expect_invalid_argument([&] { f.encoder.forward(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"SimbaEncoder 'enc'", "4x2", "5xB"});
  testing::expect_invalid_argument([&] { f.encoder.predict(Eigen::MatrixXd::Zero(6, 2)); },
                                   {"SimbaEncoder 'enc'", "6x2", "5xB"});
  f.encoder.forward(Eigen::MatrixXd::Zero(5, 3));
  testing::expect_invalid_argument([&] { f.encoder.backward(Eigen::MatrixXd::Zero(5, 3)); },
                                   {"SimbaEncoder 'enc'", "5x3", "4x3"});
  ParameterStore<double> store;
  EXPECT_THROW(SimbaEncoder<double>(store, "bad", 3, 4, -1), std::invalid_argument);
}

TEST(SimbaEncoder, FloatMatchesDouble) {
  EncoderFixture f;
  ParameterStore<float> store;
  SimbaEncoder<float> encoder(store, "enc", 5, 4, 2, {2});
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(9);
  const Eigen::MatrixXd x = random_matrix(5, 3, rng), dy = random_matrix(4, 3, rng);
  EXPECT_LT((encoder.forward(x.cast<float>()).cast<double>() - f.encoder.forward(x))
                .cwiseAbs()
                .maxCoeff(),
            1e-4);
  EXPECT_LT((encoder.predict(x.cast<float>()).cast<double>() - f.encoder.predict(x))
                .cwiseAbs()
                .maxCoeff(),
            1e-4);
  f.store.zero_grad();
  EXPECT_LT((encoder.backward(dy.cast<float>()).cast<double>() - f.encoder.backward(dy))
                .cwiseAbs()
                .maxCoeff(),
            1e-3);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-3);
}

}  // namespace
}  // namespace simba_encoder_test
}  // namespace simba
