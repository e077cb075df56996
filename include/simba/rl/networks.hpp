// The actor and critic networks of SAC: an encoder (SimBa or the MLP baseline, chosen at run time)
// and a head, owning one ParameterStore each.
#pragma once

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/models/encoder.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/models/value_head.hpp"

namespace simba {

// Which encoder a network uses. For "simba", `depth` is the number of residual blocks (may be 0);
// for "mlp", the number of Linear+ReLU layers (at least 1).
struct NetworkConfig {
  std::string arch = "simba";
  Index hidden = 128;
  Index depth = 1;
};

inline void validate(const NetworkConfig& c, const std::string& where) {
  require(c.arch == "simba" || c.arch == "mlp", where,
          "arch must be \"simba\" or \"mlp\", got \"" + c.arch + "\"");
  require(c.hidden > 0, where, "hidden width must be positive");
  require(c.arch == "simba" ? c.depth >= 0 : c.depth >= 1, where,
          c.arch == "simba" ? "the number of blocks must be >= 0"
                            : "the number of layers must be >= 1");
}

template <typename Scalar>
std::unique_ptr<Encoder<Scalar>> make_encoder(ParameterStore<Scalar>& store,
                                              const std::string& name, Index input_dim,
                                              const NetworkConfig& c) {
  validate(c, name);
  if (c.arch == "simba")
    return std::make_unique<SimbaEncoder<Scalar>>(store, name, input_dim, c.hidden, c.depth);
  return std::make_unique<MlpEncoder<Scalar>>(store, name, input_dim, c.hidden, c.depth);
}

namespace detail {

// What Actor and DeterministicActor share: an encoder chosen by NetworkConfig (make_encoder), then
// a policy Head with act_dim outputs (constructed as Head(store, name, input_dim, act_dim)), both
// registering into one ParameterStore in that order (`actor.encoder.*`, then `actor.head.*`), which
// is allocated with all parameters zero; reset_parameters() initialises the encoder, then the head,
// from one engine. Movable (noexcept; the layers view the store's heap-held table, so they stay
// valid), not copyable; clone() is the deep copy with independent parameters. Only a base: the
// networks (Derived, which befriends it for its zero-parameter constructor) add their passes.
template <class Derived, typename Scalar, class Head>
class PolicyNetwork {
 public:
  PolicyNetwork(const PolicyNetwork&) = delete;
  PolicyNetwork& operator=(const PolicyNetwork&) = delete;
  PolicyNetwork(PolicyNetwork&&) noexcept = default;
  PolicyNetwork& operator=(PolicyNetwork&&) noexcept = default;

  void reset_parameters(Rng& rng) {
    encoder_->reset_parameters(rng);
    head_.reset_parameters(rng);
  }

  // Same configuration, values and gradients; independent storage; no training caches.
  Derived clone() const {
    Derived copy(observation_dim(), action_dim(), config_);
    copy.store_.values() = store_.values();
    copy.store_.grads() = store_.grads();
    return copy;
  }

  const NetworkConfig& config() const { return config_; }
  Index observation_dim() const { return encoder_->input_dim(); }
  Index action_dim() const { return head_.action_dim(); }
  ParameterStore<Scalar>& params() { return store_; }
  const ParameterStore<Scalar>& params() const { return store_; }
  // The layers, for their parameters and the head's raw outputs of the last forward (for
  // TanhGaussianHead: mean() before tanh, raw_log_std() before its bounding).
  Encoder<Scalar>& encoder() { return *encoder_; }
  const Encoder<Scalar>& encoder() const { return *encoder_; }
  Head& head() { return head_; }
  const Head& head() const { return head_; }

 protected:
  // Built and allocated, parameters zero.
  PolicyNetwork(Index obs_dim, Index act_dim, const NetworkConfig& config)
      : config_(config),
        encoder_(make_encoder(store_, "actor.encoder", obs_dim, config)),
        head_(store_, "actor.head", encoder_->output_dim(), act_dim) {
    store_.allocate();
  }
  // Built, allocated and initialised from rng.
  PolicyNetwork(Index obs_dim, Index act_dim, const NetworkConfig& config, Rng& rng)
      : PolicyNetwork(obs_dim, act_dim, config) {
    reset_parameters(rng);
  }
  ~PolicyNetwork() = default;

  NetworkConfig config_;
  ParameterStore<Scalar> store_;  // declared before the layers: they register into it
  std::unique_ptr<Encoder<Scalar>> encoder_;
  Head head_;
};

}  // namespace detail

// Policy network: normalised observation (obs_dim x B) -> tanh-Gaussian action (act_dim x B).
// Parameters `actor.encoder.*`, `actor.head.*` (detail::PolicyNetwork). A value: movable
// (noexcept), not copyable; clone() is the deep copy with independent parameters.
template <typename Scalar>
class Actor : public detail::PolicyNetwork<Actor<Scalar>, Scalar, TanhGaussianHead<Scalar>> {
  using Base = detail::PolicyNetwork<Actor<Scalar>, Scalar, TanhGaussianHead<Scalar>>;
  friend Base;
  using Base::encoder_;
  using Base::head_;

 public:
  Actor(Index obs_dim, Index act_dim, const NetworkConfig& config, Rng& rng)
      : Base(obs_dim, act_dim, config, rng) {}

  // Reparameterised sample with caller-given standard normal noise (act_dim x B); caches for
  // backward. log_prob() (1 x B) refers to the same call.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs,
                                const ConstMatrixRef<Scalar>& noise) {
    return head_.forward(encoder_->forward(obs), noise);
  }
  const Matrix<Scalar>& log_prob() const { return head_.log_prob(); }

  // Adds the parameter gradients of a loss with the given gradients wrt the last forward's
  // action and log-probability.
  void backward(const ConstMatrixRef<Scalar>& d_action, const ConstMatrixRef<Scalar>& d_log_prob) {
    encoder_->backward(head_.backward(d_action, d_log_prob));
  }

  // Acting without caches: tanh(mean) when deterministic, else a sample with the given noise.
  Matrix<Scalar> deterministic(const ConstMatrixRef<Scalar>& obs) const {
    return head_.deterministic(encoder_->predict(obs));
  }
  Matrix<Scalar> sample(const ConstMatrixRef<Scalar>& obs,
                        const ConstMatrixRef<Scalar>& noise) const {
    return head_.sample(encoder_->predict(obs), noise).action;
  }
  // The same two into buffers owned by the network (apart from forward's caches): bit-identical
  // to deterministic() and sample(), allocation-free once a batch size has been seen, not
  // thread-safe. The result is valid until the next infer_*() call.
  const Matrix<Scalar>& infer_deterministic(const ConstMatrixRef<Scalar>& obs) {
    return head_.infer_deterministic(encoder_->infer(obs));
  }
  const Matrix<Scalar>& infer_sample(const ConstMatrixRef<Scalar>& obs,
                                     const ConstMatrixRef<Scalar>& noise) {
    return head_.infer_sample(encoder_->infer(obs), noise);
  }

 private:
  // Built and allocated, parameters zero.
  Actor(Index obs_dim, Index act_dim, const NetworkConfig& config)
      : Base(obs_dim, act_dim, config) {}
};

// Q network: concat(normalised observation, action) ((obs_dim + act_dim) x B) -> Q (1 x B).
// A value like Actor: movable, not copyable, clone() for a target network.
template <typename Scalar>
class Critic {
 public:
  Critic(Index obs_dim, Index act_dim, const NetworkConfig& config, Rng& rng)
      : Critic(obs_dim, act_dim, config) {
    reset_parameters(rng);
  }
  Critic(const Critic&) = delete;
  Critic& operator=(const Critic&) = delete;
  Critic(Critic&&) noexcept = default;
  Critic& operator=(Critic&&) noexcept = default;

  // Same configuration, values and gradients; independent storage; no training caches.
  Critic clone() const {
    Critic copy(obs_dim_, input_dim() - obs_dim_, config_);
    copy.store_.values() = store_.values();
    copy.store_.grads() = store_.grads();
    return copy;
  }

  void reset_parameters(Rng& rng) {
    encoder_->reset_parameters(rng);
    head_.reset_parameters(rng);
  }

  const NetworkConfig& config() const { return config_; }
  Index input_dim() const { return encoder_->input_dim(); }
  Index observation_dim() const { return obs_dim_; }
  ParameterStore<Scalar>& params() { return store_; }
  const ParameterStore<Scalar>& params() const { return store_; }

  // Encoder output of the last forward (the critic's final features, for plasticity metrics).
  const Matrix<Scalar>& features() const { return *features_; }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs_action) {
    features_ = &encoder_->forward(obs_action);
    return head_.forward(*features_);
  }
  // Returns dL/d(obs_action); adds parameter gradients unless kInputOnly.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_q,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return encoder_->backward(head_.backward(d_q, mode), mode);
  }
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& obs_action) const {
    return head_.predict(encoder_->predict(obs_action));
  }
  // predict into buffers owned by the network (apart from forward's caches): bit-identical,
  // allocation-free once a batch size has been seen, not thread-safe; valid until the next infer().
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& obs_action) {
    return head_.infer(encoder_->infer(obs_action));
  }
  // The final features (encoder output) for obs_action, without touching the training caches.
  Matrix<Scalar> predict_features(const ConstMatrixRef<Scalar>& obs_action) const {
    return encoder_->predict(obs_action);
  }

 private:
  // Built and allocated, parameters zero.
  Critic(Index obs_dim, Index act_dim, const NetworkConfig& config)
      : config_(config),
        obs_dim_(obs_dim),
        encoder_(
            make_encoder(store_, "critic.encoder", checked_input_dim(obs_dim, act_dim), config)),
        head_(store_, "critic.head", encoder_->output_dim()) {
    store_.allocate();
  }

  // obs_dim + act_dim, refused before the sum can overflow.
  static Index checked_input_dim(Index obs_dim, Index act_dim) {
    require(
        obs_dim >= 0 && obs_dim <= kMaxParameters && act_dim >= 0 && act_dim <= kMaxParameters,
        "Critic",
        "observation and action dimensions must be in [0, " + std::to_string(kMaxParameters) + "]");
    return obs_dim + act_dim;
  }

  NetworkConfig config_;
  ParameterStore<Scalar> store_;
  Index obs_dim_;
  std::unique_ptr<Encoder<Scalar>> encoder_;
  ValueHead<Scalar> head_;
  // Into the encoder's heap-held output buffer: still valid after a move of the Critic.
  const Matrix<Scalar>* features_ = nullptr;
};

}  // namespace simba
