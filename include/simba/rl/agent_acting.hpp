// The acting interface of the off-policy agents (Sac, Td3, SimbaV2Sac): observe(), act() and
// act_batch(), with one checking policy, and the steps their actions are built from.
#pragma once

#include <stdexcept>
#include <type_traits>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/rl/transition_batch_checks.hpp"

namespace simba {

// The names an agent's acting messages start with, e.g. {"Sac::observe", "Sac::act",
// "Sac::act_batch"}.
struct ActingNames {
  const char* observe;
  const char* act;
  const char* act_batch;
};

// Base (CRTP) of an agent that acts on raw observations normalised by its RSNorm. Scalar is the
// agent's (and its actor's) scalar, NormScalar the RSNorm's. Derived provides
//   static constexpr ActingNames kActingNames;
//   Index observation_dim() const, Index action_dim() const;
//   RunningNorm<NormScalar>& rsnorm();
//   template <typename Obs> const Matrix<Scalar>& act_checked(const Eigen::MatrixBase<Obs>&, bool)
//     the actions (act_dim x N) for obs_dim x N raw observations of the right shape, built with
//     normalize_for_acting() and, for a tanh-Gaussian actor, tanh_policy_action(); it throws
//     std::domain_error, with nothing changed, for a non-finite observation or action.
// Checking policy: a wrong shape throws std::invalid_argument, a non-finite value
// std::domain_error; nothing changes when either is thrown. Steady-state acting allocates nothing:
// every buffer is resized only when the number of observations changes, apart from update()'s.
template <typename Derived, typename Scalar, typename NormScalar = Scalar>
class AgentActing {
 public:
  // Adds one raw observation (obs_dim values) to the RSNorm statistics (once per environment
  // step). NaN or infinite values (after conversion to NormScalar), and values whose square would
  // overflow the statistics, throw std::domain_error naming the entry (observe_into_rsnorm,
  // transition_batch_checks.hpp).
  void observe(const Eigen::Ref<const Eigen::VectorXd>& obs) {
    const char* where = Derived::kActingNames.observe;
    require_shape(where, "observation", obs.rows(), obs.cols(), self().observation_dim(), 1);
    observe_into_rsnorm<NormScalar>(where, self().rsnorm(), obs);
  }

  // An action in [-1, 1]^A for one raw observation (the agent's act_checked). Does not change the
  // RSNorm statistics. A wrong size throws std::invalid_argument; an observation that is not
  // finite after conversion to NormScalar (for float, |x| <= FLT_MAX), or so large that the
  // networks overflow (a non-finite action), std::domain_error.
  // Allocates the returned vector; the overload below writes into the caller's.
  Eigen::VectorXd act(const Eigen::Ref<const Eigen::VectorXd>& obs, bool deterministic) {
    Eigen::VectorXd action(self().action_dim());
    act(obs, deterministic, action);
    return action;
  }

  // The same action written into `action` (act_dim values; std::invalid_argument otherwise,
  // leaving it unchanged), bit for bit; allocation-free once the agent has acted on one
  // observation.
  void act(const Eigen::Ref<const Eigen::VectorXd>& obs, bool deterministic,
           Eigen::Ref<Eigen::VectorXd> action) {
    const char* where = Derived::kActingNames.act;
    require_shape(where, "observation", obs.rows(), obs.cols(), self().observation_dim(), 1);
    require_shape(where, "action", action.rows(), action.cols(), self().action_dim(), 1);
    action = self().act_checked(obs, deterministic).col(0).template cast<double>();
  }

  // Actions for N raw observations at once (a vectorised environment): obs_dim x N -> act_dim x N,
  // column j for observation j, in one pass through the actor, with act()'s checks and
  // guarantees (0 columns: std::invalid_argument). The stochastic path draws act_dim x N standard
  // normals column by column from the agent's engine: exactly the draws of N calls
  // act(obs.col(0)), ..., act(obs.col(N - 1)) in that order, and the engine ends where they would
  // leave it. Does not change the RSNorm statistics.
  // Bits: with N = 1 the result is act()'s bit for bit. For N > 1 each column is bit-identical to
  // what the actor's batched products give for those draws, and agrees with the single calls only
  // to rounding: Eigen evaluates one column with matrix-vector and several with matrix-matrix
  // kernels, which sum in different orders (measured for Sac: within 4e-6 in float at the paper's
  // sizes, obs 17, actor h128).
  Eigen::MatrixXd act_batch(const Eigen::Ref<const Eigen::MatrixXd>& obs, bool deterministic) {
    const char* where = Derived::kActingNames.act_batch;
    require_shape(where, "observations", obs, self().observation_dim(), kAnyDim);
    require(obs.cols() > 0, where, "no observations (0 columns)");
    return self().act_checked(obs, deterministic).template cast<double>();
  }

 protected:
  AgentActing() = default;
  ~AgentActing() = default;

  // The raw observations (obs_dim x N) converted to NormScalar, checked (std::domain_error when an
  // entry is not finite) and normalised with the current RSNorm statistics (RunningNorm::infer),
  // then converted to Scalar. Returns an acting buffer (of the RSNorm when the scalars agree).
  template <typename Obs>
  const Matrix<Scalar>& normalize_for_acting(const Eigen::MatrixBase<Obs>& obs) {
    act_raw_.resize(obs.rows(), obs.cols());
    act_raw_ = obs.template cast<NormScalar>();
    if (!act_raw_.allFinite())
      throw std::domain_error(
          std::string(Derived::kActingNames.act) +
          ": observation contains NaN or infinite values (or values beyond the range of the "
          "agent's scalar); nothing changed");
    const Matrix<NormScalar>& normalized = self().rsnorm().infer(act_raw_);
    if constexpr (std::is_same_v<Scalar, NormScalar>) {
      return normalized;
    } else {
      act_obs_.resize(obs.rows(), obs.cols());
      act_obs_ = normalized.template cast<Scalar>();
      return act_obs_;
    }
  }

  // A tanh-Gaussian actor's actions on normalised observations: infer_deterministic when
  // deterministic, else infer_sample with one column of act_dim standard normals per observation
  // drawn from `rng`. A non-finite action throws std::domain_error with `rng` restored.
  template <typename Actor>
  const Matrix<Scalar>& tanh_policy_action(Actor& actor, const Matrix<Scalar>& normalized,
                                           bool deterministic, Rng& rng) {
    if (deterministic) {
      const Matrix<Scalar>& action = actor.infer_deterministic(normalized);
      if (!action.allFinite()) throw_non_finite_action();
      return action;
    }
    act_noise_.resize(self().action_dim(), normalized.cols());
    const Rng before = rng;
    fill_standard_normal(act_noise_, rng);
    const Matrix<Scalar>& action = actor.infer_sample(normalized, act_noise_);
    if (!action.allFinite()) {
      rng = before;
      throw_non_finite_action();
    }
    return action;
  }

  [[noreturn]] static void throw_non_finite_action() {
    throw std::domain_error(std::string(Derived::kActingNames.act) +
                            ": the action is not finite (the observation is so large that the "
                            "networks overflow the agent's scalar); nothing changed");
  }

  // The exploration noise of the last stochastic action (act_dim x N).
  Matrix<Scalar> act_noise_;

 private:
  Derived& self() { return static_cast<Derived&>(*this); }

  Matrix<NormScalar> act_raw_;
  Matrix<Scalar> act_obs_;  // the normalised observations in Scalar, when NormScalar differs
};

}  // namespace simba
