#include "simba/models/network.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/layers/sequential.hpp"
#include "simba/models/actor.hpp"
#include "simba/models/critic.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/optim/adamw.hpp"
#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::Network<simba::SimbaEncoder<float>>;
template class simba::Network<simba::Sequential<double>>;

namespace simba {
namespace network_test {
namespace {

using testing::random_matrix;

// Owning types: never copied by accident (a copy would alias or silently duplicate), moved
// without throwing (so std::vector relocates them by move).
template <typename T>
constexpr bool kOwningValue =
    !std::is_copy_constructible_v<T> && !std::is_copy_assignable_v<T> &&
    std::is_nothrow_move_constructible_v<T> && std::is_nothrow_move_assignable_v<T>;
static_assert(kOwningValue<Network<SimbaEncoder<float>>>);
static_assert(kOwningValue<Network<Sequential<double>>>);
static_assert(kOwningValue<Actor<float>> && kOwningValue<Critic<float>>);
static_assert(kOwningValue<Actor<double>> && kOwningValue<Critic<double>>);
static_assert(is_layer_v<Network<MlpEncoder<double>>>);

using Net = Network<SimbaEncoder<double>>;

Net make_net(std::uint64_t seed) {
  Rng rng(seed);
  return make_network<SimbaEncoder<double>>(rng, std::string("enc"), Index{3}, Index{8}, Index{2});
}

// One plain gradient step on a fixed loss, so the parameters change.
void train_one_step(Net& net, const Eigen::MatrixXd& x) {
  net.params().zero_grad();
  net.forward(x);
  net.backward(Eigen::MatrixXd::Ones(net.output_dim(), x.cols()));
  net.params().values() -= 0.1 * net.params().grads();
}

TEST(Network, BuildsAllocatesAndResetsFromTheSeed) {
  Net a = make_net(1), b = make_net(1), c = make_net(2);
  EXPECT_TRUE(a.params().allocated());
  EXPECT_EQ(a.params().group(0).name, "enc.embed.weight");
  EXPECT_EQ(a.params().values(), b.params().values());
  EXPECT_NE(a.params().values(), c.params().values());
}

// Before: a copy of an encoder shared the weights; now duplication is clone(), and the two
// change independently.
TEST(Network, CloneHasIndependentParameters) {
  Net net = make_net(3);
  Rng rng(4);
  const Eigen::MatrixXd x = random_matrix(3, 5, rng);
  Net copy = net.clone();
  EXPECT_TRUE(copy.params().same_layout(net.params()));
  EXPECT_NE(copy.params().values().data(), net.params().values().data());
  EXPECT_EQ(copy.predict(x), net.predict(x));
  const Eigen::MatrixXd before = copy.predict(x);
  const Eigen::VectorXd copy_values = copy.params().values();

  train_one_step(net, x);
  EXPECT_NE(net.predict(x), before);
  EXPECT_EQ(copy.predict(x), before);
  EXPECT_EQ(copy.params().values(), copy_values);

  train_one_step(copy, x);  // and the other way round
  const Eigen::VectorXd net_values = net.params().values();
  train_one_step(copy, x);
  EXPECT_EQ(net.params().values(), net_values);
}

TEST(Network, AMovedNetworkComputesTheSameOutputAndGradients) {
  Net net = make_net(5);
  Rng rng(6);
  const Eigen::MatrixXd x = random_matrix(3, 4, rng);
  const Eigen::MatrixXd dy = random_matrix(8, 4, rng);
  const Eigen::MatrixXd y = net.predict(x);
  net.params().zero_grad();
  net.forward(x);
  const Eigen::MatrixXd dx = net.backward(dy);
  const Eigen::VectorXd grads = net.params().grads();

  Net moved(std::move(net));
  EXPECT_EQ(moved.predict(x), y);
  EXPECT_EQ(moved.forward(x), y);
  moved.params().zero_grad();
  EXPECT_EQ(moved.backward(dy), dx);
  EXPECT_EQ(moved.params().grads(), grads);

  Net assigned = make_net(9);
  assigned = std::move(moved);
  EXPECT_EQ(assigned.predict(x), y);
  const auto report = testing::check_layer_gradients(assigned, &assigned.params(), x, rng);
  EXPECT_LT(report.max_error(), 1e-6) << report.describe();
}

TEST(Network, AVectorGrownPastItsCapacityStillWorks) {
  Rng rng(7);
  const Eigen::MatrixXd x = random_matrix(3, 2, rng);
  std::vector<Net> nets;
  std::vector<Eigen::MatrixXd> outputs;
  nets.reserve(1);
  int reallocations = 0;
  for (std::uint64_t i = 0; i < 9; ++i) {
    const auto* data = nets.data();
    nets.push_back(make_net(10 + i));
    outputs.push_back(nets.back().predict(x));
    if (i > 0 && nets.data() != data) ++reallocations;  // every element was moved
  }
  EXPECT_GE(reallocations, 3);
  for (std::size_t i = 0; i < nets.size(); ++i) {
    EXPECT_EQ(nets[i].predict(x), outputs[i]) << i;
    EXPECT_EQ(nets[i].forward(x), outputs[i]) << i;
    nets[i].params().zero_grad();
    nets[i].backward(Eigen::MatrixXd::Ones(8, 2));
    EXPECT_GT(nets[i].params().grads().cwiseAbs().sum(), 0.0) << i;
  }
  nets.erase(nets.begin());  // shifts every element by move assignment
  EXPECT_EQ(nets[0].predict(x), outputs[1]);
}

// AdamW keeps the store's heap-held table, not the store: before, it kept a ParameterStore*, and a
// step after the store moved used the moved-from handle (std::logic_error).
TEST(Network, AnOptimiserFollowsItsStoreThroughAMove) {
  ParameterStore<double> store;
  Linear<double> layer(store, "fc", 3, 2);
  store.allocate();
  AdamW<double> optimizer(store, {/*lr=*/0.1});
  ParameterStore<double> moved = std::move(store);
  moved.grads().setOnes();
  const Vector<double> before = moved.values();
  optimizer.step();
  EXPECT_EQ(&optimizer.store(), &moved.table());
  EXPECT_GT((moved.values() - before).cwiseAbs().minCoeff(), 0.0);
  EXPECT_EQ(layer.weight().data(), moved.values().data());
}

TEST(Network, ASequentialOfYourOwnListing) {
  auto build = [](ParameterStore<double>& s) {
    Sequential<double> m(s, "mlp");
    m.add<Linear<double>>("fc0", 2, 4);
    m.add<ReLU<double>>("relu0", 4);
    m.add<Linear<double>>("fc1", 4, 1);
    return m;
  };
  Rng rng(12);
  Network<Sequential<double>> net(build, rng);
  EXPECT_EQ(net.params().groups().size(), 4u);
  auto copy = net.clone();
  const Eigen::MatrixXd x = random_matrix(2, 3, rng);
  EXPECT_EQ(copy.predict(x), net.predict(x));
  net.params().values().setZero();
  EXPECT_NE(copy.predict(x), net.predict(x));
}

// ---- Actor and Critic (models/actor.hpp, models/critic.hpp) -------------------------------------

TEST(Networks, CriticCloneIsAnIndependentTarget) {
  Rng rng(13);
  Critic<double> critic(3, 2, {"simba", 8, 1}, rng);
  Critic<double> target = critic.clone();
  const Eigen::MatrixXd x = random_matrix(5, 4, rng);
  EXPECT_EQ(target.predict(x), critic.predict(x));
  EXPECT_EQ(target.observation_dim(), 3);
  EXPECT_EQ(target.input_dim(), 5);
  const Eigen::MatrixXd before = target.predict(x);
  critic.params().zero_grad();
  critic.forward(x);
  critic.backward(Eigen::MatrixXd::Ones(1, 4));
  critic.params().values() -= 0.1 * critic.params().grads();
  EXPECT_NE(critic.predict(x), before);
  EXPECT_EQ(target.predict(x), before);

  std::vector<Critic<double>> critics;
  critics.push_back(std::move(critic));
  critics.push_back(std::move(target));
  EXPECT_EQ(critics[1].predict(x), before);
  critics[0].forward(x);
  EXPECT_EQ(critics[0].features().cols(), 4);  // still the moved encoder's buffer
}

TEST(Networks, ActorCloneAndMove) {
  Rng rng(14);
  Actor<double> actor(3, 2, {"mlp", 8, 2}, rng);
  Actor<double> copy = actor.clone();
  const Eigen::MatrixXd obs = random_matrix(3, 4, rng);
  EXPECT_EQ(copy.deterministic(obs), actor.deterministic(obs));
  actor.params().values().array() += 0.5;
  EXPECT_NE(copy.deterministic(obs), actor.deterministic(obs));
  const Eigen::MatrixXd a = actor.deterministic(obs);
  Actor<double> moved(std::move(actor));
  EXPECT_EQ(moved.deterministic(obs), a);
  EXPECT_EQ(moved.config().arch, "mlp");
}

// Issue 9: --actor-hidden 2147483648 (and INT64_MAX) overflowed the store's size arithmetic
// and ended in std::bad_alloc; now refused with a message naming the group and the limit.
TEST(Networks, RefusesHiddenWidthsPastTheParameterLimit) {
  const std::string limit = std::to_string(kMaxParameters);
  const Index kInt64Max = std::numeric_limits<Index>::max();
  for (const char* arch : {"simba", "mlp"})
    for (const Index hidden : {Index{1} << 31, kInt64Max, Index{1} << 20}) {
      Rng rng(1);
      testing::expect_invalid_argument(
          [&] {
            Actor<float> a(3, 1, {arch, hidden, 2}, rng);
          },
          {limit});
      testing::expect_invalid_argument(
          [&] {
            Critic<float> c(3, 1, {arch, hidden, 2}, rng);
          },
          {limit});
    }
  Rng rng(1);
  testing::expect_invalid_argument(
      [&] {
        Critic<float> c(kInt64Max, 1, {"simba", 4, 1}, rng);
      },
      {"Critic", limit});
  // Deep networks are refused before any block is built (the loop would take minutes).
  testing::expect_invalid_argument(
      [&] {
        Actor<float> a(3, 1, {"simba", 64, kInt64Max}, rng);
      },
      {"blocks", limit});
  testing::expect_invalid_argument(
      [&] {
        Actor<float> a(3, 1, {"mlp", 64, kInt64Max}, rng);
      },
      {"layers", limit});
}

}  // namespace
}  // namespace network_test
}  // namespace simba
