#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "simba/core/init.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/layers/sequential.hpp"
#include "simba/models/actor.hpp"
#include "simba/models/critic.hpp"
#include "simba/models/gaussian_actor.hpp"
#include "simba/models/network.hpp"
#include "simba/models/network_config.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/optim/adamw.hpp"
#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

namespace simba {
namespace network_models_test {
namespace {

using testing::random_matrix;
using Mat = Eigen::MatrixXd;

std::vector<std::string> names(const ParameterStore<double>& store) {
  std::vector<std::string> out;
  for (const auto& g : store.groups()) out.push_back(g.name);
  return out;
}

// ---- The library's networks keep the store layout and the initial values of the owner classes
// they replace: the encoder registered first, then the head, into one store allocated with zeros,
// then reset in the same order from one engine. Checkpoints and every published result depend on
// both, so each network is compared with that sequence written out by hand.

TEST(ActorModel, ActorHasTheLayoutAndInitialValuesOfEncoderThenHead) {
  for (const NetworkConfig& config : {NetworkConfig{"simba", 8, 1}, NetworkConfig{"mlp", 6, 2}}) {
    ParameterStore<double> store;
    auto encoder = make_encoder(store, "actor.encoder", 3, config);
    TanhGaussianHead<double> head(store, "actor.head", encoder->output_dim(), 2);
    store.allocate();
    Rng reference_rng(5);
    encoder->reset_parameters(reference_rng);
    head.reset_parameters(reference_rng);

    Rng rng(5);
    Actor<double> actor(3, 2, config, rng);
    EXPECT_EQ(names(actor.params()), names(store)) << config.arch;
    EXPECT_TRUE(actor.params().same_layout(store));
    EXPECT_EQ(actor.params().values(), store.values()) << config.arch;
    EXPECT_EQ(rng(), reference_rng()) << "the actor drew a different number of values";
  }
}

TEST(ActorModel, DeterministicActorCriticAndPpoActorKeepTheirLayoutAndInitialValues) {
  const NetworkConfig config{"simba", 8, 1};
  {
    ParameterStore<double> store;
    auto encoder = make_encoder(store, "actor.encoder", 3, config);
    DeterministicTanhHead<double> head(store, "actor.head", encoder->output_dim(), 2);
    store.allocate();
    Rng reference_rng(6), rng(6);
    encoder->reset_parameters(reference_rng);
    head.reset_parameters(reference_rng);
    DeterministicActor<double> actor(3, 2, config, rng);
    EXPECT_EQ(names(actor.params()), names(store));
    EXPECT_EQ(actor.params().values(), store.values());
  }
  {
    ParameterStore<double> store;
    auto encoder = make_encoder(store, "critic.encoder", 5, config);
    ValueHead<double> head(store, "critic.head", encoder->output_dim());
    store.allocate();
    Rng reference_rng(7), rng(7);
    encoder->reset_parameters(reference_rng);
    head.reset_parameters(reference_rng);
    Critic<double> critic(3, 2, config, rng);
    EXPECT_EQ(names(critic.params()), names(store));
    EXPECT_EQ(critic.params().values(), store.values());
  }
  {
    ParameterStore<double> store;
    auto encoder = make_encoder(store, "actor.encoder", 3, config);
    Linear<double> mean(store, "actor.mean", encoder->output_dim(), 2, Init::orthogonal(0.01));
    Parameter<double> log_std = store.parameter("actor.log_std", 2, 1);
    store.allocate();
    Rng reference_rng(8), rng(8);
    encoder->reset_parameters(reference_rng);
    mean.reset_parameters(reference_rng);
    log_std.value().setConstant(-0.5);
    PpoActor<double> actor(3, 2, config, -0.5, rng);
    EXPECT_EQ(names(actor.params()), names(store));
    EXPECT_EQ(actor.params().values(), store.values());
  }
}

// Actor is Network<ActorModel>: the same network built through Network's own constructor from a
// builder of the model is the same function with the same parameters.
TEST(ActorModel, ActorIsTheNetworkOfItsModel) {
  const NetworkConfig config{"simba", 8, 1};
  Rng rng_a(9), rng_b(9);
  Actor<double> actor(3, 2, config, rng_a);
  Network<ActorModel<double>> net(
      builder_of<ActorModel<double>>(std::string("actor"), Index{3}, Index{2}, config), rng_b);
  EXPECT_EQ(names(net.params()), names(actor.params()));
  EXPECT_EQ(net.params().values(), actor.params().values());
  Rng data(10);
  const Mat obs = random_matrix(3, 4, data), noise = random_matrix(2, 4, data);
  EXPECT_EQ(net.forward(obs, noise), actor.forward(obs, noise));
  EXPECT_EQ(net.log_prob(), actor.log_prob());
}

// ---- A user's own actor: a model written outside the library (a SimBa encoder and a tanh-Gaussian
// head, with a Linear in front), owned by Network<>, trained with AdamW and cloned.

template <typename Scalar>
class MyActorModel {
 public:
  using scalar_type = Scalar;

  MyActorModel(ParameterStore<Scalar>& store, const std::string& name, Index obs_dim, Index act_dim)
      : name_(name),
        pre_(store, name + ".pre", obs_dim, 6, Init::orthogonal(1.0)),
        encoder_(store, name + ".encoder", 6, 8, 1),
        head_(store, name + ".head", 8, act_dim) {}

  const std::string& name() const { return name_; }
  Index input_dim() const { return pre_.input_dim(); }
  Index output_dim() const { return head_.action_dim(); }
  void reset_parameters(Rng& rng) {
    pre_.reset_parameters(rng);
    encoder_.reset_parameters(rng);
    head_.reset_parameters(rng);
  }
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs,
                                const ConstMatrixRef<Scalar>& noise) {
    return head_.forward(encoder_.forward(pre_.forward(obs)), noise);
  }
  const Matrix<Scalar>& log_prob() const { return head_.log_prob(); }
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_action,
                                 const ConstMatrixRef<Scalar>& d_log_prob,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return pre_.backward(encoder_.backward(head_.backward(d_action, d_log_prob, mode), mode), mode);
  }

 private:
  std::string name_;
  Linear<Scalar> pre_;
  SimbaEncoder<Scalar> encoder_;
  TanhGaussianHead<Scalar> head_;
};

using MyActor = Network<MyActorModel<double>>;

MyActor make_my_actor(Rng& rng) {
  return MyActor([](ParameterStore<double>& s) { return MyActorModel<double>(s, "policy", 3, 2); },
                 rng);
}

// dObs and every parameter gradient of L = sum(dA .* action) + sum(dL .* log_prob) at fixed
// noise, through the composed model, against central differences.
TEST(UserActorModel, NetworkOfAUserModelHasTheComposedGradients) {
  Rng rng(11);
  MyActor actor = make_my_actor(rng);
  EXPECT_EQ(actor.params().groups().front().name, "policy.pre.weight");
  const Mat obs = random_matrix(3, 4, rng), noise = random_matrix(2, 4, rng);
  const Mat dy = random_matrix(3, 4, rng);
  const auto forward = [&](const Mat& in) -> Mat {
    Mat out(3, in.cols());
    out.topRows(2) = actor.forward(in, noise);
    out.bottomRows(1) = actor.log_prob();
    return out;
  };
  const auto backward = [&](const Mat& g) -> Mat {
    return actor.backward(g.topRows(2), g.bottomRows(1));
  };
  const auto report = testing::check_gradients(forward, backward, obs, dy, &actor.params());
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, actor.params().size());

  const auto input_only = testing::check_gradients(
      forward,
      [&](const Mat& g) -> Mat {
        return actor.backward(g.topRows(2), g.bottomRows(1), GradMode::kInputOnly);
      },
      obs, dy, &actor.params(), GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
}

// AdamW steps on the network's store lower a loss; a clone taken before them keeps its values,
// and stepping the clone leaves the original alone.
TEST(UserActorModel, TrainsWithAdamWAndItsCloneIsIndependent) {
  Rng rng(12);
  MyActor actor = make_my_actor(rng);
  MyActor frozen = actor.clone();
  EXPECT_EQ(frozen.params().values(), actor.params().values());
  EXPECT_TRUE(frozen.params().same_layout(actor.params()));

  const Mat obs = random_matrix(3, 16, rng), noise = random_matrix(2, 16, rng);
  const Mat target = Mat::Constant(2, 16, 0.5);
  // Squared distance of the action to a target, minus the mean log-probability.
  const auto loss_and_grads = [&](MyActor& net) {
    net.params().zero_grad();
    const Mat a = net.forward(obs, noise);
    const double loss = (a - target).squaredNorm() / 16.0 - net.log_prob().mean();
    net.backward(2.0 * (a - target) / 16.0, Mat::Constant(1, 16, -1.0 / 16.0));
    return loss;
  };
  AdamW<double> opt(actor.params(), AdamWConfig{1e-2, 0.9, 0.999, 1e-8, 0.0});
  const double first = loss_and_grads(actor);
  for (int step = 0; step < 50; ++step) {
    loss_and_grads(actor);
    opt.step();
  }
  EXPECT_LT(loss_and_grads(actor), first - 0.1);

  const Eigen::VectorXd trained = actor.params().values();
  EXPECT_NE(frozen.params().values(), trained);
  EXPECT_NEAR(loss_and_grads(frozen), first, 1e-12);  // the clone is still the initial network
  AdamW<double> frozen_opt(frozen.params(), AdamWConfig{1e-2, 0.9, 0.999, 1e-8, 0.0});
  for (int step = 0; step < 3; ++step) {
    loss_and_grads(frozen);
    frozen_opt.step();
  }
  EXPECT_EQ(actor.params().values(), trained);
}

// ---- An actor with a layer-shaped head is a layer: it goes into a Sequential (after a layer of
// the user's), its parameters are named under the Sequential's, and the whole chain is owned by
// Network<> and has the composed gradients.
TEST(UserActorModel, DeterministicActorModelGoesIntoASequential) {
  using Policy = ActorModel<double, DeterministicTanhHead<double>>;
  auto build = [](ParameterStore<double>& s) {
    Sequential<double> net(s, "policy");
    net.add<Linear<double>>("pre", 3, 5);
    net.add<ReLU<double>>("relu", 5);
    net.add<Policy>("actor", Index{5}, Index{2}, NetworkConfig{"simba", 8, 1});
    return net;
  };
  Rng rng(13);
  Network<Sequential<double>> net(build, rng);
  EXPECT_EQ(net.output_dim(), 2);
  EXPECT_EQ(net.params().groups()[2].name, "policy.actor.encoder.embed.weight");
  EXPECT_EQ(net.params().groups().back().name, "policy.actor.head.bias");
  EXPECT_EQ(net.model().layer<Policy>(2).config().hidden, 8);

  const Mat obs = random_matrix(3, 4, rng);
  const auto report = testing::check_layer_gradients(net, &net.params(), obs, rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, net.params().size());
  const Mat a = net.predict(obs);
  EXPECT_LT(a.cwiseAbs().maxCoeff(), 1.0);  // tanh
  EXPECT_EQ(net.infer(obs), a);
}

// ---- The critic's two inputs: forward(obs, action) is forward on [obs ; action], and backward's
// row blocks are the gradients wrt each input (checked by finite differences on the stack).
TEST(CriticModel, TwoInputsAreTheirStackAndBackwardSplitsByRows) {
  Rng rng(14);
  Critic<double> critic(3, 2, NetworkConfig{"simba", 8, 1}, rng);
  EXPECT_EQ(critic.observation_dim(), 3);
  EXPECT_EQ(critic.action_dim(), 2);
  const Mat obs = random_matrix(3, 4, rng), act = random_matrix(2, 4, rng);
  Mat stacked(5, 4);
  stacked << obs, act;
  const Mat q = critic.forward(obs, act);
  EXPECT_EQ(q, critic.forward(stacked));
  EXPECT_EQ(critic.predict(obs, act), critic.predict(stacked));

  const auto report = testing::check_layer_gradients(critic, &critic.params(), stacked, rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();

  // dL/daction alone, as SAC's actor loss takes it: the bottom rows of the input-only backward.
  critic.forward(obs, act);
  const Mat d_q = random_matrix(1, 4, rng);
  const Mat d_action = critic.backward(d_q, GradMode::kInputOnly).bottomRows(2);
  const double step = 1e-6;
  for (Index k = 0; k < act.size(); ++k) {
    Mat up = act, down = act;
    up(k) += step;
    down(k) -= step;
    const double numeric =
        (d_q.cwiseProduct(critic.predict(obs, up) - critic.predict(obs, down))).sum() / (2 * step);
    EXPECT_NEAR(d_action(k), numeric, 1e-6 * std::max(1.0, std::abs(numeric)));
  }
  testing::expect_invalid_argument([&] { critic.forward(obs, random_matrix(2, 3, rng)); },
                                   {"CriticModel 'critic'", "action"});
}

}  // namespace
}  // namespace network_models_test
}  // namespace simba
