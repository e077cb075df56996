#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "simba/models/network.hpp"
#include "simba/v2/simbav2_encoder.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::SimbaV2Encoder<float>;
template class simba::SimbaV2Encoder<double>;

namespace simba {
namespace v2_simbav2_encoder_test {
namespace {

using testing::random_matrix;

struct Fixture {
  Fixture(Index in = 3, Index hidden = 4, Index blocks = 2, Index expansion = 2)
      : encoder(store, "enc", in, hidden, blocks, expansion) {
    store.allocate();
    Rng rng(1);
    encoder.reset_parameters(rng);
  }
  ParameterStore<double> store;
  SimbaV2Encoder<double> encoder;
};

TEST(SimbaV2Encoder, GroupsInDataFlowOrder) {
  Fixture f(3, 4, 2, 2);
  std::vector<std::string> names;
  for (const auto& g : f.store.groups()) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"enc.embed.dense.weight", "enc.embed.scaler.value",
                                             "enc.block0.fc1.weight", "enc.block0.scaler.value",
                                             "enc.block0.fc2.weight", "enc.block0.alpha.value",
                                             "enc.block1.fc1.weight", "enc.block1.scaler.value",
                                             "enc.block1.fc2.weight", "enc.block1.alpha.value"}));
  EXPECT_EQ(f.encoder.input_dim(), 3);
  EXPECT_EQ(f.encoder.output_dim(), 4);
  EXPECT_EQ(f.encoder.num_blocks(), 2);
  // alpha: init 1 / (L + 1) with L = 2, scale 1 / sqrt(hidden).
  EXPECT_EQ(f.store.value(f.store.find("enc.block1.alpha.value")),
            Eigen::MatrixXd::Constant(4, 1, 0.5));
}

TEST(SimbaV2Encoder, ForwardIsTheEmbedderThenTheBlocks) {
  Fixture f(3, 4, 2, 2);
  Rng rng(2);
  f.store.values() += 0.2 * random_matrix(f.store.size(), 1, rng);
  // The same layers built alone on a store with the same layout and values.
  ParameterStore<double> store;
  HyperEmbedder<double> embed(store, "enc.embed", 3, 4);
  HyperLerpBlock<double> b0(store, "enc.block0", 4, 2, 2), b1(store, "enc.block1", 4, 2, 2);
  store.allocate();
  ASSERT_TRUE(store.same_layout(f.store));
  store.values() = f.store.values();
  const Eigen::MatrixXd x = random_matrix(3, 5, rng);
  const Eigen::MatrixXd expected = b1.predict(b0.predict(embed.predict(x)));
  const Eigen::MatrixXd z = f.encoder.forward(x);
  EXPECT_EQ(z, expected);
  EXPECT_EQ(f.encoder.predict(x), z);
  EXPECT_LT((z.colwise().norm().array() - 1.0).abs().maxCoeff(), 1e-14);
}

TEST(SimbaV2Encoder, GradientsMatchFiniteDifferences) {
  for (const Index blocks : {0, 2}) {
    Fixture f(3, 4, blocks, 2);
    Rng rng(3);
    f.store.values() += 0.2 * random_matrix(f.store.size(), 1, rng);
    const auto report =
        testing::check_layer_gradients(f.encoder, &f.store, random_matrix(3, 3, rng), rng);
    EXPECT_LE(report.max_error(), 1e-6) << blocks << " blocks: " << report.describe();
    EXPECT_EQ(report.params_checked, f.store.size());
    const auto input_only = testing::check_layer_gradients(
        f.encoder, &f.store, random_matrix(3, 3, rng), rng, GradMode::kInputOnly);
    EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
    EXPECT_TRUE(input_only.params_untouched);
    EXPECT_LE(testing::accumulation_error(f.encoder, f.store, random_matrix(3, 3, rng), rng),
              1e-12);
  }
}

TEST(SimbaV2Encoder, ProjectVisitsEveryHyperDense) {
  Fixture f(3, 4, 2, 2);
  Rng rng(4);
  f.store.values() += 0.5 * random_matrix(f.store.size(), 1, rng);
  const Eigen::VectorXd before = f.store.values();
  f.encoder.project();
  for (const auto& g : f.store.groups()) {
    const Eigen::MatrixXd w = f.store.value(f.store.find(g.name));
    const Eigen::MatrixXd was =
        Eigen::Map<const Eigen::MatrixXd>(before.data() + g.offset, g.rows, g.cols);
    if (g.name.size() > 7 && g.name.compare(g.name.size() - 7, 7, ".weight") == 0) {
      EXPECT_LT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-14) << g.name;
    } else {
      EXPECT_EQ(w, was) << g.name << " was changed by project()";
    }
  }
}

TEST(SimbaV2Encoder, WorksInANetworkAndAsAnEncoder) {
  Rng rng(5);
  auto net = make_network<SimbaV2Encoder<float>>(rng, std::string("enc"), Index{3}, Index{8},
                                                 Index{1}, Index{4});
  const Encoder<float>& base = net.model();
  EXPECT_EQ(base.output_dim(), 8);
  const Eigen::MatrixXf x = Eigen::MatrixXf::Ones(3, 2);
  EXPECT_EQ(net.forward(x), base.predict(x));
  EXPECT_EQ(net.backward(Eigen::MatrixXf::Ones(8, 2)).rows(), 3);
}

TEST(SimbaV2Encoder, ErrorsNameLayerAndShapes) {
  Fixture f(3, 4, 1, 2);
  testing::expect_invalid_argument([&] { f.encoder.forward(Eigen::MatrixXd::Zero(2, 2)); },
                                   {"SimbaV2Encoder 'enc'", "2x2", "3xB"});
  testing::expect_invalid_argument([&] { f.encoder.predict(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"SimbaV2Encoder 'enc'", "4x2", "3xB"});
  f.encoder.forward(Eigen::MatrixXd::Zero(3, 2));
  testing::expect_invalid_argument([&] { f.encoder.backward(Eigen::MatrixXd::Zero(4, 5)); },
                                   {"SimbaV2Encoder 'enc'", "4x5", "4x2"});
  ParameterStore<float> store;
  testing::expect_invalid_argument([&] { SimbaV2Encoder<float>(store, "a", 3, 4, -1); },
                                   {"SimbaV2Encoder 'a'", "blocks"});
  testing::expect_invalid_argument([&] { SimbaV2Encoder<float>(store, "b", 3, 0, 1); },
                                   {"SimbaV2Encoder 'b'", "hidden"});
  testing::expect_invalid_argument([&] { SimbaV2Encoder<float>(store, "c", 3, 1 << 10, 1 << 10); },
                                   {"SimbaV2Encoder 'c'", "exceed the limit"});
}

TEST(SimbaV2Encoder, FloatMatchesDouble) {
  Fixture f(3, 4, 2, 2);
  ParameterStore<float> store;
  SimbaV2Encoder<float> encoder(store, "enc", 3, 4, 2, 2);
  store.allocate();
  Rng rng(6);
  f.store.values() += 0.2 * random_matrix(f.store.size(), 1, rng);
  store.values() = f.store.values().cast<float>();
  const Eigen::MatrixXd x = random_matrix(3, 4, rng), dz = random_matrix(4, 4, rng);
  EXPECT_LT((encoder.forward(x.cast<float>()).cast<double>() - f.encoder.forward(x))
                .cwiseAbs()
                .maxCoeff(),
            1e-5);
  f.store.zero_grad();
  EXPECT_LT((encoder.backward(dz.cast<float>()).cast<double>() - f.encoder.backward(dz))
                .cwiseAbs()
                .maxCoeff(),
            1e-4);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-4);
}

// infer() (layers/layer.hpp): predict's bits at two batch sizes, forward's caches untouched, also
// through the Encoder interface.
TEST(SimbaV2Encoder, InferIsPredictBitForBit) {
  Fixture f(3, 4, 2, 2);
  Rng rng(9);
  testing::expect_infer_matches_predict(f.encoder, rng);
  ParameterStore<float> store;
  SimbaV2Encoder<float> encoder(store, "enc", 5, 8, 2, 4);
  store.allocate();
  encoder.reset_parameters(rng);
  testing::expect_infer_matches_predict(encoder, rng);
  Encoder<float>& base = encoder;
  const Matrix<float> x = random_matrix(5, 2, rng).cast<float>();
  EXPECT_TRUE(testing::same_bits(base.infer(x), encoder.predict(x)));
}

}  // namespace
}  // namespace v2_simbav2_encoder_test
}  // namespace simba
