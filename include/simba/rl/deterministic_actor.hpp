// The deterministic policy network of DDPG and TD3: an encoder (SimBa or the MLP baseline, chosen
// at run time) and a DeterministicTanhHead, owning one ParameterStore.
#pragma once

#include <memory>
#include <utility>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/models/deterministic_tanh_head.hpp"
#include "simba/models/encoder.hpp"
#include "simba/rl/networks.hpp"

namespace simba {

// Normalised observation (obs_dim x B) -> action tanh(Linear(encoder(obs))) (act_dim x B).
// Parameters `actor.encoder.*`, `actor.head.*` (detail::PolicyNetwork, rl/networks.hpp, as Actor).
// A value like Actor: movable (noexcept), not copyable; clone() is the deep copy with independent
// parameters (a target actor).
template <typename Scalar>
class DeterministicActor : public detail::PolicyNetwork<DeterministicActor<Scalar>, Scalar,
                                                        DeterministicTanhHead<Scalar>> {
  using Base =
      detail::PolicyNetwork<DeterministicActor<Scalar>, Scalar, DeterministicTanhHead<Scalar>>;
  friend Base;
  using Base::encoder_;
  using Base::head_;

 public:
  DeterministicActor(Index obs_dim, Index act_dim, const NetworkConfig& config, Rng& rng)
      : Base(obs_dim, act_dim, config, rng) {}

  // Training: caches for backward.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& obs) {
    return head_.forward(encoder_->forward(obs));
  }
  // Returns dL/dobs; adds parameter gradients unless kInputOnly.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_action,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return encoder_->backward(head_.backward(d_action, mode), mode);
  }
  // Without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& obs) const {
    return head_.predict(encoder_->predict(obs));
  }
  // predict into buffers owned by the network (apart from forward's caches): bit-identical,
  // allocation-free once a batch size has been seen, not thread-safe; valid until the next infer().
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& obs) {
    return head_.infer(encoder_->infer(obs));
  }

 private:
  // Built and allocated, parameters zero.
  DeterministicActor(Index obs_dim, Index act_dim, const NetworkConfig& config)
      : Base(obs_dim, act_dim, config) {}
};

}  // namespace simba
