#include "simba/layers/sequential.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::Sequential<float>;
template class simba::Sequential<double>;

namespace simba {
namespace sequential_test {
namespace {

using testing::random_matrix;

struct ChainFixture {
  ChainFixture() : net(store, "net") {
    net.add<Linear<double>>("fc", 3, 5);
    net.add<ReLU<double>>("relu", 5);
    net.add<LayerNorm<double>>("ln", 5);
    store.allocate();
    Rng rng(1);
    net.reset_parameters(rng);
    store.values() += 0.2 * random_matrix(store.size(), 1, rng);
  }
  ParameterStore<double> store;
  Sequential<double> net;
};

TEST(Sequential, IsTheCompositionOfItsLayersInListOrder) {
  ChainFixture f;
  std::vector<std::string> names;
  for (const auto& g : f.store.groups()) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"net.fc.weight", "net.fc.bias", "net.ln.scale",
                                             "net.ln.bias"}));
  EXPECT_EQ(f.net.size(), 3u);
  EXPECT_EQ(f.net.input_dim(), 3);
  EXPECT_EQ(f.net.output_dim(), 5);

  Rng rng(2);
  const Eigen::MatrixXd x = random_matrix(3, 6, rng);
  auto& fc = f.net.layer<Linear<double>>(0);
  auto& ln = f.net.layer<LayerNorm<double>>(2);
  const Eigen::MatrixXd expected = ln.predict(fc.predict(x).cwiseMax(0.0));
  EXPECT_EQ(f.net.predict(x), expected);
  EXPECT_EQ(f.net.forward(x), expected);
  EXPECT_THROW(f.net.layer<ReLU<double>>(0), std::invalid_argument);
  EXPECT_THROW(f.net.layer<ReLU<double>>(3), std::out_of_range);
}

TEST(Sequential, GradientsInBothModes) {
  ChainFixture f;
  Rng rng(3);
  const Eigen::MatrixXd x = random_matrix(3, 4, rng);
  const auto report = testing::check_layer_gradients(f.net, &f.store, x, rng);
  EXPECT_LT(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, f.store.size());
  const auto input_only =
      testing::check_layer_gradients(f.net, &f.store, x, rng, GradMode::kInputOnly);
  EXPECT_LT(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_LT(testing::accumulation_error(f.net, f.store, x, rng), 1e-12);
}

TEST(Sequential, RefusesMismatchedWidthsLateAddsAndEmptyUse) {
  ParameterStore<double> store;
  Sequential<double> net(store, "net");
  EXPECT_THROW(net.predict(Eigen::MatrixXd::Zero(2, 2)), std::logic_error);
  net.add<Linear<double>>("fc", 3, 5);
  testing::expect_invalid_argument([&] { net.add<ReLU<double>>("relu", 4); },
                                   {"Sequential 'net'", "net.relu", "4", "net.fc", "5"});
  EXPECT_EQ(net.size(), 1u);
  store.allocate();
  EXPECT_THROW(net.add<ReLU<double>>("late", 5), std::logic_error);
  testing::expect_invalid_argument([&] { net.forward(Eigen::MatrixXd::Zero(2, 2)); },
                                   {"Sequential 'net'", "2x2", "3xB"});
  net.forward(Eigen::MatrixXd::Zero(3, 2));
  testing::expect_invalid_argument([&] { net.backward(Eigen::MatrixXd::Zero(5, 3)); },
                                   {"Sequential 'net'", "5x3", "5x2"});
}

TEST(Sequential, PushBackTakesALayerBuiltOnTheStore) {
  ParameterStore<double> store;
  Sequential<double> net(store, "net");
  net.push_back(Linear<double>(store, "custom.fc", 2, 2));
  net.add<ReLU<double>>("relu", 2);
  store.allocate();
  EXPECT_EQ(store.group(0).name, "custom.fc.weight");
  EXPECT_EQ(net.layer<ReLU<double>>(1).name(), "net.relu");
}

}  // namespace
}  // namespace sequential_test
}  // namespace simba
