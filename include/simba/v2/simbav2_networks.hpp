// SimbaV2's actor and critic: the models (an encoder and a head, with the projection that keeps
// their HyperDense weights on the sphere, docs/conventions.md#simbav2-layers) and the Network<>s
// that own them, constructed like SimBa's Actor and Critic.
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/models/critic.hpp"
#include "simba/models/network.hpp"
#include "simba/v2/hyper_categorical_value_head.hpp"
#include "simba/v2/hyper_tanh_gaussian_head.hpp"
#include "simba/v2/simbav2_encoder.hpp"

namespace simba {

// The encoder's sizes, named as NetworkConfig's: `depth` is the number of blocks. The reference
// uses hidden 128 with 1 block for the actor and hidden 512 with 2 blocks for the critic
// (simbav2_actor_defaults / simbav2_critic_defaults).
struct SimbaV2NetworkConfig {
  Index hidden = 128;
  Index depth = 1;
  Index expansion = 4;
};
inline SimbaV2NetworkConfig simbav2_actor_defaults() { return {128, 1, 4}; }
inline SimbaV2NetworkConfig simbav2_critic_defaults() { return {512, 2, 4}; }

// Normalised observation (obs_dim x B) -> SimbaV2Encoder -> HyperTanhGaussianHead -> action
// (act_dim x B). Groups `<name>.encoder.*`, then `<name>.head.*`; reset_parameters() initialises
// them in that order (the HyperDense rows start on the sphere). project() re-normalises every
// HyperDense weight vector: call it after each optimiser step of the network. The passes are
// those of ActorModel with a stochastic head (models/actor.hpp), except that sample() returns the
// action with its log-density. Movable, not copyable.
template <typename Scalar>
class SimbaV2ActorModel {
 public:
  using scalar_type = Scalar;

  SimbaV2ActorModel(ParameterStore<Scalar>& store, const std::string& name, Index obs_dim,
                    Index act_dim, const SimbaV2NetworkConfig& config)
      : name_(name),
        config_(config),
        encoder_(store, name + ".encoder", obs_dim, config.hidden, config.depth, config.expansion),
        head_(store, name + ".head", config.hidden, act_dim) {}

  const std::string& name() const { return name_; }
  const SimbaV2NetworkConfig& config() const { return config_; }
  Index input_dim() const { return encoder_.input_dim(); }
  Index output_dim() const { return head_.action_dim(); }
  Index observation_dim() const { return encoder_.input_dim(); }
  Index action_dim() const { return head_.action_dim(); }
  SimbaV2Encoder<Scalar>& encoder() { return encoder_; }
  const SimbaV2Encoder<Scalar>& encoder() const { return encoder_; }
  HyperTanhGaussianHead<Scalar>& head() { return head_; }
  const HyperTanhGaussianHead<Scalar>& head() const { return head_; }

  void reset_parameters(Rng& rng) {
    encoder_.reset_parameters(rng);
    head_.reset_parameters(rng);
  }
  void project() {
    encoder_.project();
    head_.project();
  }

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
  std::string name_;
  SimbaV2NetworkConfig config_;
  SimbaV2Encoder<Scalar> encoder_;
  HyperTanhGaussianHead<Scalar> head_;
};

// Distributional Q: [RSNorm(obs) ; action] ((obs_dim + act_dim) x B) -> SimbaV2Encoder ->
// HyperCategoricalValueHead -> log-probabilities over the support (atoms x B), with probs() and
// q() (1 x B) of the same call. Groups `<name>.encoder.*`, then `<name>.head.*`. Two inputs as
// CriticModel's (models/critic.hpp): it meets the layer shape on their concatenation (output the
// log-probabilities), backward returns dL/d[obs ; action], and forward(obs, action) stacks them
// into a buffer of its own. project() as for SimbaV2ActorModel; a target critic (clone(), then
// Polyak updates of its params()) is never projected. Movable, not copyable.
template <typename Scalar>
class SimbaV2CriticModel {
 public:
  using scalar_type = Scalar;

  SimbaV2CriticModel(ParameterStore<Scalar>& store, const std::string& name, Index obs_dim,
                     Index act_dim, const SimbaV2NetworkConfig& config,
                     const CategoricalSupport& support = {})
      : name_(name),
        label_("SimbaV2CriticModel '" + name + "'"),
        config_(config),
        obs_dim_(checked_dim(obs_dim)),
        encoder_(store, name + ".encoder", obs_dim + checked_dim(act_dim), config.hidden,
                 config.depth, config.expansion),
        head_(store, name + ".head", config.hidden, support) {}

  const std::string& name() const { return name_; }
  const SimbaV2NetworkConfig& config() const { return config_; }
  Index input_dim() const { return encoder_.input_dim(); }
  Index output_dim() const { return head_.atoms(); }
  Index observation_dim() const { return obs_dim_; }
  Index action_dim() const { return input_dim() - obs_dim_; }
  Index atoms() const { return head_.atoms(); }
  const Vector<Scalar>& support() const { return head_.support(); }
  SimbaV2Encoder<Scalar>& encoder() { return encoder_; }
  const SimbaV2Encoder<Scalar>& encoder() const { return encoder_; }
  HyperCategoricalValueHead<Scalar>& head() { return head_; }
  const HyperCategoricalValueHead<Scalar>& head() const { return head_; }

  void reset_parameters(Rng& rng) {
    encoder_.reset_parameters(rng);
    head_.reset_parameters(rng);
  }
  void project() {
    encoder_.project();
    head_.project();
  }

  // Log-probabilities (atoms x B), caching for backward; probs() and q() refer to the same call.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs_action) {
    return head_.forward(encoder_.forward(obs_action));
  }
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs,
                                const ConstMatrixRef<Scalar>& action) {
    detail::stack_inputs(label_, obs_dim_, action_dim(), obs, action, stacked_);
    return forward(stacked_);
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
  // The same with the gradient wrt the log-probabilities only (the layer shape's backward).
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_log_probs,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return encoder_.backward(head_.backward(d_log_probs, mode), mode);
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
  // A dimension in [0, kMaxParameters], so that obs_dim + act_dim cannot overflow.
  Index checked_dim(Index dim) const {
    require(
        dim >= 0 && dim <= kMaxParameters, label_,
        "observation and action dimensions must be in [0, " + std::to_string(kMaxParameters) + "]");
    return dim;
  }

  std::string name_;
  std::string label_;
  SimbaV2NetworkConfig config_;
  Index obs_dim_;
  SimbaV2Encoder<Scalar> encoder_;
  HyperCategoricalValueHead<Scalar> head_;
  Matrix<Scalar> stacked_;  // forward(obs, action)'s input
};

static_assert(is_layer_v<SimbaV2CriticModel<float>> && is_layer_v<SimbaV2CriticModel<double>>);

// SimbaV2's policy: Network<SimbaV2ActorModel> named `actor` (groups `actor.encoder.*`,
// `actor.head.*`), constructed as SimBa's Actor. A value: movable, not copyable; clone()
// (Network's) is the deep copy with independent parameters.
template <typename Scalar>
class SimbaV2Actor : public Network<SimbaV2ActorModel<Scalar>> {
 public:
  using Base = Network<SimbaV2ActorModel<Scalar>>;

  SimbaV2Actor(Index obs_dim, Index act_dim, const SimbaV2NetworkConfig& config, Rng& rng)
      : Base(builder_of<SimbaV2ActorModel<Scalar>>(std::string("actor"), obs_dim, act_dim, config),
             rng) {}
  // From clone()'s result.
  SimbaV2Actor(Base&& network) noexcept : Base(std::move(network)) {}  // NOLINT(google-explicit-*)
};

// SimbaV2's distributional Q network: Network<SimbaV2CriticModel> named `critic` (groups
// `critic.encoder.*`, `critic.head.*`), constructed as SimBa's Critic, the support last.
template <typename Scalar>
class SimbaV2Critic : public Network<SimbaV2CriticModel<Scalar>> {
 public:
  using Base = Network<SimbaV2CriticModel<Scalar>>;

  SimbaV2Critic(Index obs_dim, Index act_dim, const SimbaV2NetworkConfig& config, Rng& rng,
                const CategoricalSupport& support = {})
      : Base(builder_of<SimbaV2CriticModel<Scalar>>(std::string("critic"), obs_dim, act_dim, config,
                                                    support),
             rng) {}
  // From clone()'s result.
  SimbaV2Critic(Base&& network) noexcept : Base(std::move(network)) {}  // NOLINT(google-explicit-*)
};

// The projection for a Network<Model> whose model has project() (a SimbaV2Encoder, a
// HyperDense, a Sequential-free composite of your own): re-normalises every HyperDense weight
// vector of the network's model. Call it after each optimiser step of that network only.
template <typename Model>
void project(Network<Model>& network) {
  network.model().project();
}

}  // namespace simba
