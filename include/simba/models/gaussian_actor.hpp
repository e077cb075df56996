// PPO's policy network: GaussianActorModel (an encoder, a linear mean and a state-independent log
// standard deviation) and PpoActor, the network that owns one.
#pragma once

#include <memory>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/linear.hpp"
#include "simba/models/encoder.hpp"
#include "simba/models/network.hpp"
#include "simba/models/network_config.hpp"

namespace simba {

// Normalised observation (obs_dim x B) -> a diagonal Gaussian N(mean, diag(exp(log_std))^2) over
// unsquashed actions (act_dim), the usual PPO policy: mean = Linear(encoder(obs)) (orthogonal
// gain 0.01, so the initial policy is centred on 0), log_std an act_dim x 1 parameter initialised
// to `init_log_std`. Parameters, in this order: `<name>.encoder.*`, `<name>.mean.*`,
// `<name>.log_std`; reset_parameters() initialises them in the same order.
//   forward(obs) -> mean (act_dim x B), keeping what backward needs.
//   backward(d_mean: act_dim x B, d_log_std: act_dim x 1) adds the parameter gradients of a loss
//   with those gradients wrt the last forward's mean and the log-std parameter.
//   infer_mean(obs): forward's mean into a separate buffer without caches (allocation-free once a
//   batch size has been seen). log_std() is the parameter.
// The encoder's input-gradient is computed and discarded (observations are data). Not a layer
// (backward takes two gradients). Movable, not copyable.
template <typename Scalar>
class GaussianActorModel {
 public:
  using scalar_type = Scalar;

  GaussianActorModel(ParameterStore<Scalar>& store, std::string name, Index obs_dim, Index act_dim,
                     const NetworkConfig& config, double init_log_std)
      : name_(std::move(name)),
        config_(config),
        init_log_std_(init_log_std),
        encoder_(make_encoder(store, name_ + ".encoder", obs_dim, config)),
        mean_(store, name_ + ".mean", encoder_->output_dim(), act_dim, Init::orthogonal(0.01)),
        log_std_(store.parameter(name_ + ".log_std", act_dim, 1)) {}

  const std::string& name() const { return name_; }
  const NetworkConfig& config() const { return config_; }
  Index input_dim() const { return encoder_->input_dim(); }
  Index output_dim() const { return mean_.output_dim(); }
  Index observation_dim() const { return encoder_->input_dim(); }
  Index action_dim() const { return mean_.output_dim(); }
  ConstMatrixMap<Scalar> log_std() const { return log_std_.value(); }

  void reset_parameters(Rng& rng) {
    encoder_->reset_parameters(rng);
    mean_.reset_parameters(rng);
    log_std_.value().setConstant(static_cast<Scalar>(init_log_std_));
  }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs) {
    return mean_.forward(encoder_->forward(obs));
  }
  void backward(const ConstMatrixRef<Scalar>& d_mean, const ConstMatrixRef<Scalar>& d_log_std) {
    static const std::string where = "PpoActor::backward";  // built once: no allocation
    require_shape(where, "log-std gradient", d_log_std, action_dim(), 1);
    encoder_->backward(mean_.backward(d_mean));
    log_std_.grad() += d_log_std;
  }
  const Matrix<Scalar>& infer_mean(const ConstMatrixRef<Scalar>& obs) {
    return mean_.infer(encoder_->infer(obs));
  }

 private:
  std::string name_;
  NetworkConfig config_;
  double init_log_std_;
  std::unique_ptr<Encoder<Scalar>> encoder_;
  Linear<Scalar> mean_;
  Parameter<Scalar> log_std_;
};

// PPO's policy: Network<GaussianActorModel> named `actor` (parameters `actor.encoder.*`,
// `actor.mean.*`, `actor.log_std`). A value: movable, not copyable; clone() (Network's).
template <typename Scalar>
class PpoActor : public Network<GaussianActorModel<Scalar>> {
 public:
  using Base = Network<GaussianActorModel<Scalar>>;

  PpoActor(Index obs_dim, Index act_dim, const NetworkConfig& config, double init_log_std, Rng& rng)
      : Base(builder_of<GaussianActorModel<Scalar>>(std::string("actor"), obs_dim, act_dim, config,
                                                    init_log_std),
             rng) {}
  // From clone()'s result.
  PpoActor(Base&& network) noexcept : Base(std::move(network)) {}  // NOLINT(google-explicit-*)
};

}  // namespace simba
