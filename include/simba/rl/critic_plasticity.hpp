// Plasticity metrics of a SAC agent's critic during training (paper section 4.1 and appendix D):
// dormant ratio, srank and feature norm of the critic's final features (encoder output, before the
// value head) on a batch of stored transitions.
#pragma once

#include <cstdint>
#include <string>

#include "simba/analysis/plasticity.hpp"
#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/sac.hpp"

namespace simba {

// How critic_plasticity draws its probe batch.
struct CriticPlasticityOptions {
  Index batch_size = 256;  // transitions drawn uniformly with replacement from the buffer
  int critic = 0;          // which critic (with clipped double Q there are two)
  PlasticityOptions thresholds;
};

// Draws batch_size transitions from `buffer` with an engine seeded by `seed` (its own: no engine of
// training moves), normalises their observations with the agent's current RSNorm statistics, and
// returns the plasticity metrics of critic(options.critic)'s final features on (s, a). Uses the
// networks' const predict path, so nothing the next update reads changes: a run that logs these
// trains bit-identically to one that does not. It allocates its batch and an SVD: a diagnostic for
// evaluation time, not for the update loop. Throws std::logic_error on an empty buffer and
// std::invalid_argument on a bad option or a buffer of other dimensions.
// Agent: Sac, Td3 or any agent template with observation_dim(), action_dim(), num_critics(),
// critic(i) and rsnorm().
template <template <typename> class Agent, typename Scalar>
PlasticityMetrics critic_plasticity(const Agent<Scalar>& agent, const ReplayBuffer<Scalar>& buffer,
                                    std::uint64_t seed,
                                    const CriticPlasticityOptions& options = {}) {
  constexpr const char* kName = "critic_plasticity";
  require(options.batch_size > 0, kName,
          "batch_size must be positive, got " + std::to_string(options.batch_size));
  require(options.critic >= 0 && options.critic < agent.num_critics(), kName,
          "critic " + std::to_string(options.critic) + " out of range: the agent has " +
              std::to_string(agent.num_critics()));
  require(
      buffer.obs_dim() == agent.observation_dim() && buffer.act_dim() == agent.action_dim(), kName,
      "buffer holds " + std::to_string(buffer.obs_dim()) + "-d observations and " +
          std::to_string(buffer.act_dim()) + "-d actions, the agent expects " +
          std::to_string(agent.observation_dim()) + " and " + std::to_string(agent.action_dim()));
  Rng rng(seed);
  typename ReplayBuffer<Scalar>::Batch batch;
  buffer.sample(options.batch_size, rng, batch);
  Matrix<Scalar> obs_action(agent.observation_dim() + agent.action_dim(), options.batch_size);
  obs_action.topRows(agent.observation_dim()) = agent.rsnorm().predict(batch.obs);
  obs_action.bottomRows(agent.action_dim()) = batch.action;
  const Matrix<Scalar> features = agent.critic(options.critic).predict_features(obs_action);
  return plasticity_metrics(features, options.thresholds);
}

}  // namespace simba
