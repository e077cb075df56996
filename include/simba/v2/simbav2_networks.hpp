// SimbaV2's actor and critic as values: an encoder and a head on one ParameterStore each, with the
// projection that keeps their HyperDense weights on the sphere
// (docs/conventions.md#simbav2-layers).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/models/network.hpp"
#include "simba/v2/hyper_categorical_value_head.hpp"
#include "simba/v2/hyper_tanh_gaussian_head.hpp"
#include "simba/v2/simbav2_encoder.hpp"

namespace simba {

// The encoder's sizes. The reference uses hidden 128 with 1 block for the actor and hidden 512
// with 2 blocks for the critic (simbav2_actor_defaults / simbav2_critic_defaults).
struct SimbaV2NetworkConfig {
  Index hidden = 128;
  Index blocks = 1;
  Index expansion = 4;
};
inline SimbaV2NetworkConfig simbav2_actor_defaults() { return {128, 1, 4}; }
inline SimbaV2NetworkConfig simbav2_critic_defaults() { return {512, 2, 4}; }

// Policy network: normalised observation (obs_dim x B) -> SimbaV2Encoder -> HyperTanhGaussianHead
// -> action (act_dim x B). Groups `actor.encoder.*`, `actor.head.*`.
// project() re-normalises every HyperDense weight vector: call it after each optimiser step of
// this network (the constructor's initialisation is already projected). A value: movable, not
// copyable; clone() is the deep copy with independent parameters.
template <typename Scalar>
class SimbaV2Actor {
 public:
  SimbaV2Actor(Index obs_dim, Index act_dim, const SimbaV2NetworkConfig& config, Rng& rng)
      : SimbaV2Actor(obs_dim, act_dim, config) {
    reset_parameters(rng);
  }
  SimbaV2Actor(const SimbaV2Actor&) = delete;
  SimbaV2Actor& operator=(const SimbaV2Actor&) = delete;
  SimbaV2Actor(SimbaV2Actor&&) noexcept = default;
  SimbaV2Actor& operator=(SimbaV2Actor&&) noexcept = default;

  // Same configuration, values and gradients; independent storage; no training caches.
  SimbaV2Actor clone() const {
    SimbaV2Actor copy(observation_dim(), action_dim(), config_);
    copy.store_.values() = store_.values();
    copy.store_.grads() = store_.grads();
    return copy;
  }

  // Initial values, drawn only from rng; the HyperDense rows start on the sphere.
  void reset_parameters(Rng& rng) {
    encoder_.reset_parameters(rng);
    head_.reset_parameters(rng);
  }
  void project() {
    encoder_.project();
    head_.project();
  }

  const SimbaV2NetworkConfig& config() const { return config_; }
  Index observation_dim() const { return encoder_.input_dim(); }
  Index action_dim() const { return head_.action_dim(); }
  ParameterStore<Scalar>& params() { return store_; }
  const ParameterStore<Scalar>& params() const { return store_; }
  SimbaV2Encoder<Scalar>& encoder() { return encoder_; }
  const SimbaV2Encoder<Scalar>& encoder() const { return encoder_; }
  HyperTanhGaussianHead<Scalar>& head() { return head_; }
  const HyperTanhGaussianHead<Scalar>& head() const { return head_; }

  // Reparameterised sample with caller-given standard normal noise (act_dim x B); caches for
  // backward. log_prob() (1 x B) refers to the same call.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs,
                                const ConstMatrixRef<Scalar>& noise) {
    return head_.forward(encoder_.forward(obs), noise);
  }
  const Matrix<Scalar>& log_prob() const { return head_.log_prob(); }

  // Returns dL/dobs for a loss with the given gradients wrt the last forward's action and
  // log-probability; adds parameter gradients unless kInputOnly.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_action,
                                 const ConstMatrixRef<Scalar>& d_log_prob,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return encoder_.backward(head_.backward(d_action, d_log_prob, mode), mode);
  }

  // Acting without caches: tanh(mean), or a sample with the given noise.
  Matrix<Scalar> deterministic(const ConstMatrixRef<Scalar>& obs) const {
    return head_.deterministic(encoder_.predict(obs));
  }
  TanhGaussianSample<Scalar> sample(const ConstMatrixRef<Scalar>& obs,
                                    const ConstMatrixRef<Scalar>& noise) const {
    return head_.sample(encoder_.predict(obs), noise);
  }

  // deterministic() and sample() through the layers' infer(), in the head's buffers: allocation-
  // free once a batch size has been seen, not thread-safe; valid until the next infer_*() call.
  // inferred_log_prob() (1 x B) is infer_sample()'s log-density.
  const Matrix<Scalar>& infer_deterministic(const ConstMatrixRef<Scalar>& obs) {
    return head_.infer_deterministic(encoder_.infer(obs));
  }
  const Matrix<Scalar>& infer_sample(const ConstMatrixRef<Scalar>& obs,
                                     const ConstMatrixRef<Scalar>& noise) {
    return head_.infer_sample(encoder_.infer(obs), noise);
  }
  const Matrix<Scalar>& inferred_log_prob() const { return head_.inferred_log_prob(); }

 private:
  // Built and allocated, parameters zero.
  SimbaV2Actor(Index obs_dim, Index act_dim, const SimbaV2NetworkConfig& config)
      : config_(config),
        encoder_(store_, "actor.encoder", obs_dim, config.hidden, config.blocks, config.expansion),
        head_(store_, "actor.head", config.hidden, act_dim) {
    store_.allocate();
  }

  SimbaV2NetworkConfig config_;
  ParameterStore<Scalar> store_;  // declared before the layers: they register into it
  SimbaV2Encoder<Scalar> encoder_;
  HyperTanhGaussianHead<Scalar> head_;
};

// Distributional Q network: [RSNorm(obs) ; action] (input_dim x B) -> SimbaV2Encoder ->
// HyperCategoricalValueHead -> log-probabilities over the support (atoms x B) and Q (1 x B).
// Groups `critic.encoder.*`, `critic.head.*`. project() as for SimbaV2Actor; a target critic
// (clone(), then Polyak updates of its params()) is never projected.
template <typename Scalar>
class SimbaV2Critic {
 public:
  SimbaV2Critic(Index input_dim, const SimbaV2NetworkConfig& config, Rng& rng,
                CategoricalSupport support = {})
      : SimbaV2Critic(input_dim, config, support) {
    reset_parameters(rng);
  }
  SimbaV2Critic(const SimbaV2Critic&) = delete;
  SimbaV2Critic& operator=(const SimbaV2Critic&) = delete;
  SimbaV2Critic(SimbaV2Critic&&) noexcept = default;
  SimbaV2Critic& operator=(SimbaV2Critic&&) noexcept = default;

  SimbaV2Critic clone() const {
    SimbaV2Critic copy(input_dim(), config_, support_);
    copy.store_.values() = store_.values();
    copy.store_.grads() = store_.grads();
    return copy;
  }

  void reset_parameters(Rng& rng) {
    encoder_.reset_parameters(rng);
    head_.reset_parameters(rng);
  }
  void project() {
    encoder_.project();
    head_.project();
  }

  const SimbaV2NetworkConfig& config() const { return config_; }
  Index input_dim() const { return encoder_.input_dim(); }
  Index atoms() const { return head_.atoms(); }
  const Vector<Scalar>& support() const { return head_.support(); }
  ParameterStore<Scalar>& params() { return store_; }
  const ParameterStore<Scalar>& params() const { return store_; }
  SimbaV2Encoder<Scalar>& encoder() { return encoder_; }
  const SimbaV2Encoder<Scalar>& encoder() const { return encoder_; }
  HyperCategoricalValueHead<Scalar>& head() { return head_; }
  const HyperCategoricalValueHead<Scalar>& head() const { return head_; }

  // Log-probabilities (atoms x B), caching for backward; probs() and q() refer to the same call.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs_action) {
    return head_.forward(encoder_.forward(obs_action));
  }
  const Matrix<Scalar>& probs() const { return head_.probs(); }
  const Matrix<Scalar>& q() const { return head_.q(); }
  // The last forward's logits (atoms x B), before the log-softmax.
  const Matrix<Scalar>& logits() const { return head_.logits(); }

  // Returns dL/d(obs_action) for a loss with gradients wrt the last forward's log-probabilities
  // (the cross-entropy's: -target / B) and Q (the actor's); adds parameter gradients unless
  // kInputOnly (the actor's loss through the critic).
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_log_probs,
                                 const ConstMatrixRef<Scalar>& d_q,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return encoder_.backward(head_.backward(d_log_probs, d_q, mode), mode);
  }

  // Without caches: log-probabilities, Q.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& obs_action) const {
    return head_.predict(encoder_.predict(obs_action));
  }
  Matrix<Scalar> predict_q(const ConstMatrixRef<Scalar>& obs_action) const {
    return head_.predict_q(encoder_.predict(obs_action));
  }
  // predict's and predict_q's results through the layers' infer(), in the head's buffers:
  // allocation-free once a batch size has been seen, not thread-safe; valid until the next
  // infer*() call. infer_q() is infer() returning the Q of the same pass.
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& obs_action) {
    return head_.infer(encoder_.infer(obs_action));
  }
  const Matrix<Scalar>& infer_q(const ConstMatrixRef<Scalar>& obs_action) {
    infer(obs_action);
    return head_.inferred_q();
  }

 private:
  SimbaV2Critic(Index input_dim, const SimbaV2NetworkConfig& config,
                const CategoricalSupport& support)
      : config_(config),
        support_(support),
        encoder_(store_, "critic.encoder", input_dim, config.hidden, config.blocks,
                 config.expansion),
        head_(store_, "critic.head", config.hidden, support) {
    store_.allocate();
  }

  SimbaV2NetworkConfig config_;
  CategoricalSupport support_;
  ParameterStore<Scalar> store_;
  SimbaV2Encoder<Scalar> encoder_;
  HyperCategoricalValueHead<Scalar> head_;
};

// The projection for a Network<Model> whose model has project() (a SimbaV2Encoder, a
// HyperDense, a Sequential-free composite of your own): re-normalises every HyperDense weight
// vector of the network's model. Call it after each optimiser step of that network only.
template <typename Model>
void project(Network<Model>& network) {
  network.model().project();
}

}  // namespace simba
