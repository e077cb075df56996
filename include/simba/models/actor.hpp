// SimBa's policy networks: ActorModel (an encoder chosen by NetworkConfig, then a policy head) and
// the networks that own one, Actor (SAC's tanh-Gaussian policy) and DeterministicActor (DDPG's and
// TD3's).
#pragma once

#include <memory>
#include <string>
#include <type_traits>
#include <utility>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/models/deterministic_tanh_head.hpp"
#include "simba/models/encoder.hpp"
#include "simba/models/network.hpp"
#include "simba/models/network_config.hpp"
#include "simba/models/tanh_gaussian_head.hpp"

namespace simba {

// Normalised observation (obs_dim x B) -> encoder (make_encoder(config)) -> Head -> action
// (act_dim x B). Head is constructed as Head(store, "<name>.head", encoder width, act_dim) and
// must offer action_dim(); the encoder and then the head declare their parameters (`<name>.
// encoder.*`, then `<name>.head.*`) and reset_parameters() initialises them in that order from one
// engine. The passes are the head's, with the encoder in front:
//   - A head meeting the layer shape (DeterministicTanhHead, a user's): the model meets it too
//     (forward(obs), predict(obs), infer(obs), backward(d_action, mode) -> dL/dobs), so it can
//     be a Network<> and go into a Sequential.
//   - A stochastic head taking noise (TanhGaussianHead): forward(obs, noise) -> action with
//     log_prob() of the same call; backward(d_action, d_log_prob, mode) -> dL/dobs; acting
//     without caches through deterministic(obs) and sample(obs, noise), or allocation-free
//     through infer_deterministic(obs) and infer_sample(obs, noise) (see TanhGaussianHead).
// Movable (the encoder is held on the heap: its buffers stay put when the model moves), not
// copyable (its layers view the store).
template <typename Scalar, typename Head = TanhGaussianHead<Scalar>>
class ActorModel {
 public:
  using scalar_type = Scalar;
  using head_type = Head;

  ActorModel(ParameterStore<Scalar>& store, std::string name, Index obs_dim, Index act_dim,
             const NetworkConfig& config)
      : name_(std::move(name)),
        config_(config),
        encoder_(make_encoder(store, name_ + ".encoder", obs_dim, config)),
        head_(store, name_ + ".head", encoder_->output_dim(), act_dim) {}

  const std::string& name() const { return name_; }
  const NetworkConfig& config() const { return config_; }
  Index input_dim() const { return encoder_->input_dim(); }
  Index output_dim() const { return head_.action_dim(); }
  Index observation_dim() const { return encoder_->input_dim(); }
  Index action_dim() const { return head_.action_dim(); }
  Encoder<Scalar>& encoder() { return *encoder_; }
  const Encoder<Scalar>& encoder() const { return *encoder_; }
  Head& head() { return head_; }
  const Head& head() const { return head_; }

  void reset_parameters(Rng& rng) {
    encoder_->reset_parameters(rng);
    head_.reset_parameters(rng);
  }

  // ---- A layer-shaped head.
  template <typename H = Head, std::enable_if_t<is_layer_v<H>, int> = 0>
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs) {
    return head_.forward(encoder_->forward(obs));
  }
  template <typename H = Head, std::enable_if_t<is_layer_v<H>, int> = 0>
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& obs) const {
    return head_.predict(encoder_->predict(obs));
  }
  // predict into buffers owned by the model (apart from forward's caches): bit-identical,
  // allocation-free once a batch size has been seen, not thread-safe; valid until the next infer().
  template <typename H = Head, std::enable_if_t<is_layer_v<H>, int> = 0>
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& obs) {
    return head_.infer(encoder_->infer(obs));
  }
  template <typename H = Head, std::enable_if_t<is_layer_v<H>, int> = 0>
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_action,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return encoder_->backward(head_.backward(d_action, mode), mode);
  }

  // ---- A stochastic head (caller-given standard normal noise, act_dim x B).
  // Reparameterised sample; caches for backward. log_prob() (1 x B) refers to the same call.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs,
                                const ConstMatrixRef<Scalar>& noise) {
    return head_.forward(encoder_->forward(obs), noise);
  }
  const Matrix<Scalar>& log_prob() const { return head_.log_prob(); }
  // Returns dL/dobs for a loss with the given gradients wrt the last forward's action and
  // log-probability; adds parameter gradients unless kInputOnly.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_action,
                                 const ConstMatrixRef<Scalar>& d_log_prob,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return encoder_->backward(head_.backward(d_action, d_log_prob, mode), mode);
  }
  // Acting without caches: tanh(mean), or a sample with the given noise.
  Matrix<Scalar> deterministic(const ConstMatrixRef<Scalar>& obs) const {
    return head_.deterministic(encoder_->predict(obs));
  }
  Matrix<Scalar> sample(const ConstMatrixRef<Scalar>& obs,
                        const ConstMatrixRef<Scalar>& noise) const {
    return head_.sample(encoder_->predict(obs), noise).action;
  }
  // The same two into buffers owned by the model (apart from forward's caches): bit-identical to
  // deterministic() and sample(), allocation-free once a batch size has been seen, not
  // thread-safe. The result is valid until the next infer_*() call.
  const Matrix<Scalar>& infer_deterministic(const ConstMatrixRef<Scalar>& obs) {
    return head_.infer_deterministic(encoder_->infer(obs));
  }
  const Matrix<Scalar>& infer_sample(const ConstMatrixRef<Scalar>& obs,
                                     const ConstMatrixRef<Scalar>& noise) {
    return head_.infer_sample(encoder_->infer(obs), noise);
  }
  const Matrix<Scalar>& inferred_log_prob() const { return head_.inferred_log_prob(); }

 private:
  std::string name_;
  NetworkConfig config_;
  std::unique_ptr<Encoder<Scalar>> encoder_;
  Head head_;
};

static_assert(is_layer_v<ActorModel<float, DeterministicTanhHead<float>>> &&
              !is_layer_v<ActorModel<float, TanhGaussianHead<float>>>);

// SAC's policy: Network<ActorModel> with a TanhGaussianHead, named `actor` (parameters
// `actor.encoder.*`, `actor.head.mean.*`, `actor.head.log_std.*`). A value: movable (noexcept),
// not copyable; clone() (Network's) is the deep copy with independent parameters.
template <typename Scalar>
class Actor : public Network<ActorModel<Scalar, TanhGaussianHead<Scalar>>> {
 public:
  using Base = Network<ActorModel<Scalar, TanhGaussianHead<Scalar>>>;

  Actor(Index obs_dim, Index act_dim, const NetworkConfig& config, Rng& rng)
      : Base(builder_of<typename Base::model_type>(std::string("actor"), obs_dim, act_dim, config),
             rng) {}
  // From clone()'s result.
  Actor(Base&& network) noexcept : Base(std::move(network)) {}  // NOLINT(google-explicit-*)
};

// DDPG's and TD3's policy: Network<ActorModel> with a DeterministicTanhHead, named `actor`
// (parameters `actor.encoder.*`, `actor.head.*`): action = tanh(Linear(encoder(obs))). Meets the
// layer shape. A value like Actor; clone() gives the target actor.
template <typename Scalar>
class DeterministicActor : public Network<ActorModel<Scalar, DeterministicTanhHead<Scalar>>> {
 public:
  using Base = Network<ActorModel<Scalar, DeterministicTanhHead<Scalar>>>;

  DeterministicActor(Index obs_dim, Index act_dim, const NetworkConfig& config, Rng& rng)
      : Base(builder_of<typename Base::model_type>(std::string("actor"), obs_dim, act_dim, config),
             rng) {}
  // From clone()'s result.
  DeterministicActor(Base&& network) noexcept  // NOLINT(google-explicit-*)
      : Base(std::move(network)) {}
};

}  // namespace simba
