// SimBa's Q network: CriticModel (the concatenated observation and action through an encoder
// chosen by NetworkConfig, then a ValueHead) and Critic, the network that owns one.
#pragma once

#include <memory>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/models/encoder.hpp"
#include "simba/models/network.hpp"
#include "simba/models/network_config.hpp"
#include "simba/models/value_head.hpp"

namespace simba {

namespace detail {

// [obs ; action] into out (resized only when the batch changes), for a model whose input is the
// two stacked: what CriticModel and SimbaV2CriticModel's forward(obs, action) share.
template <typename Scalar>
void stack_inputs(const std::string& label, Index obs_dim, Index act_dim,
                  const ConstMatrixRef<Scalar>& obs, const ConstMatrixRef<Scalar>& action,
                  Matrix<Scalar>& out) {
  require_shape(label, "observation", obs, obs_dim, kAnyDim);
  require_shape(label, "action", action, act_dim, obs.cols());
  out.resize(obs_dim + act_dim, obs.cols());
  out.topRows(obs_dim) = obs;
  out.bottomRows(act_dim) = action;
}

}  // namespace detail

// Q = ValueHead(encoder([obs ; action])) (1 x B), the encoder (make_encoder(config)) declaring
// `<name>.encoder.*` and then the head `<name>.head.*`; reset_parameters() initialises them in
// that order. A model with two inputs (layers/layer.hpp): it meets the layer shape on their
// concatenation, input_dim() = obs_dim + act_dim rows with the observation on top, and
// backward(dQ) returns dL/d[obs ; action], whose top observation_dim() rows are dL/dobs and whose
// bottom action_dim() rows are dL/daction (what SAC's actor loss needs, with kInputOnly).
// forward(obs, action) and predict(obs, action) stack the two inputs first (forward into a buffer
// owned by the model: allocation-free once a batch size has been seen). act_dim may be 0 (a
// state-value function, PPO's). features() is the encoder's output of the last forward (the
// critic's final features, for plasticity metrics). Movable, not copyable.
template <typename Scalar>
class CriticModel {
 public:
  using scalar_type = Scalar;

  CriticModel(ParameterStore<Scalar>& store, std::string name, Index obs_dim, Index act_dim,
              const NetworkConfig& config)
      : name_(std::move(name)),
        label_("CriticModel '" + name_ + "'"),
        config_(config),
        obs_dim_(obs_dim),
        encoder_(
            make_encoder(store, name_ + ".encoder", checked_input_dim(obs_dim, act_dim), config)),
        head_(store, name_ + ".head", encoder_->output_dim()) {}

  const std::string& name() const { return name_; }
  const NetworkConfig& config() const { return config_; }
  Index input_dim() const { return encoder_->input_dim(); }
  Index output_dim() const { return 1; }
  Index observation_dim() const { return obs_dim_; }
  Index action_dim() const { return input_dim() - obs_dim_; }
  Encoder<Scalar>& encoder() { return *encoder_; }
  const Encoder<Scalar>& encoder() const { return *encoder_; }
  ValueHead<Scalar>& head() { return head_; }
  const ValueHead<Scalar>& head() const { return head_; }

  void reset_parameters(Rng& rng) {
    encoder_->reset_parameters(rng);
    head_.reset_parameters(rng);
  }

  // Encoder output of the last forward.
  const Matrix<Scalar>& features() const { return *features_; }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs_action) {
    features_ = &encoder_->forward(obs_action);
    return head_.forward(*features_);
  }
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs,
                                const ConstMatrixRef<Scalar>& action) {
    detail::stack_inputs(label_, obs_dim_, action_dim(), obs, action, stacked_);
    return forward(stacked_);
  }
  // Returns dL/d[obs ; action]; adds parameter gradients unless kInputOnly.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_q,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return encoder_->backward(head_.backward(d_q, mode), mode);
  }
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& obs_action) const {
    return head_.predict(encoder_->predict(obs_action));
  }
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& obs,
                         const ConstMatrixRef<Scalar>& action) const {
    Matrix<Scalar> x;
    detail::stack_inputs(label_, obs_dim_, action_dim(), obs, action, x);
    return predict(x);
  }
  // predict into buffers owned by the model (apart from forward's caches): bit-identical,
  // allocation-free once a batch size has been seen, not thread-safe; valid until the next infer().
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& obs_action) {
    return head_.infer(encoder_->infer(obs_action));
  }
  // The final features (encoder output) for obs_action, without touching the training caches.
  Matrix<Scalar> predict_features(const ConstMatrixRef<Scalar>& obs_action) const {
    return encoder_->predict(obs_action);
  }

 private:
  // obs_dim + act_dim, refused before the sum can overflow.
  static Index checked_input_dim(Index obs_dim, Index act_dim) {
    require(
        obs_dim >= 0 && obs_dim <= kMaxParameters && act_dim >= 0 && act_dim <= kMaxParameters,
        "Critic",
        "observation and action dimensions must be in [0, " + std::to_string(kMaxParameters) + "]");
    return obs_dim + act_dim;
  }

  std::string name_;
  std::string label_;
  NetworkConfig config_;
  Index obs_dim_;
  std::unique_ptr<Encoder<Scalar>> encoder_;
  ValueHead<Scalar> head_;
  // Into the encoder's heap-held output buffer: still valid after a move.
  const Matrix<Scalar>* features_ = nullptr;
  Matrix<Scalar> stacked_;  // forward(obs, action)'s input
};

static_assert(is_layer_v<CriticModel<float>> && is_layer_v<CriticModel<double>>);

// SimBa's Q network: Network<CriticModel> named `critic` (parameters `critic.encoder.*`,
// `critic.head.*`), taking [normalised observation ; action] ((obs_dim + act_dim) x B) to Q
// (1 x B). A value like Actor: movable, not copyable; clone() (Network's) for a target network.
template <typename Scalar>
class Critic : public Network<CriticModel<Scalar>> {
 public:
  using Base = Network<CriticModel<Scalar>>;

  Critic(Index obs_dim, Index act_dim, const NetworkConfig& config, Rng& rng)
      : Base(builder_of<CriticModel<Scalar>>(std::string("critic"), obs_dim, act_dim, config),
             rng) {}
  // From clone()'s result.
  Critic(Base&& network) noexcept : Base(std::move(network)) {}  // NOLINT(google-explicit-*)
};

}  // namespace simba
