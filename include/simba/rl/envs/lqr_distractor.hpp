// LQR-D: J double integrators observed together with k autocorrelated distractor dimensions, as
// defined in docs/conventions.md#lqr-d; and the finite-horizon Riccati solver that gives its exact
// optimum.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"

namespace simba::envs {

// A discrete-time linear-quadratic problem: x' = A x + B u with cost x'Qx + u'Ru per step.
struct LqrProblem {
  Eigen::MatrixXd a;  // n x n
  Eigen::MatrixXd b;  // n x m
  Eigen::MatrixXd q;  // n x n, symmetric positive semi-definite
  Eigen::MatrixXd r;  // m x m, symmetric positive definite
};

// The optimum of sum_{t < T} (x_t'Q x_t + u_t'R u_t) with no terminal cost: the optimal control is
// u_t = -gains[t] x_t and the optimal cost from x_0 is x_0' cost_to_go x_0.
struct LqrSolution {
  Eigen::MatrixXd cost_to_go;          // P_0, n x n
  std::vector<Eigen::MatrixXd> gains;  // K_0 .. K_{T-1}, each m x n
};

// Backward Riccati recursion over `horizon` steps: P_T = 0, K_t = (R + B'PB)^-1 B'PA,
// P <- Q + A'PA - A'PB K_t (symmetrised after every step against round-off drift).
// Throws std::invalid_argument on inconsistent shapes, a non-positive horizon or when R + B'PB is
// not positive definite.
inline LqrSolution solve_finite_horizon_lqr(const LqrProblem& problem, int horizon) {
  const char* where = "solve_finite_horizon_lqr";
  const Index n = problem.a.rows();
  const Index m = problem.b.cols();
  require_shape(where, "A", problem.a, n, n);
  require_shape(where, "B", problem.b, n, m);
  require_shape(where, "Q", problem.q, n, n);
  require_shape(where, "R", problem.r, m, m);
  require(horizon > 0, where, "horizon must be positive, got " + std::to_string(horizon));

  LqrSolution solution;
  solution.gains.resize(static_cast<std::size_t>(horizon));
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(n, n);
  for (int t = horizon - 1; t >= 0; --t) {
    const Eigen::MatrixXd pb = p * problem.b;                          // n x m
    const Eigen::MatrixXd s = problem.r + problem.b.transpose() * pb;  // m x m
    const Eigen::LLT<Eigen::MatrixXd> llt(s);
    require(llt.info() == Eigen::Success, where, "R + B'PB is not positive definite");
    Eigen::MatrixXd k = llt.solve(pb.transpose() * problem.a);  // m x n
    const Eigen::MatrixXd pa = p * problem.a;
    Eigen::MatrixXd next = problem.q + problem.a.transpose() * pa - problem.a.transpose() * pb * k;
    p = 0.5 * (next + next.transpose());
    solution.gains[static_cast<std::size_t>(t)] = std::move(k);
  }
  solution.cost_to_go = std::move(p);
  return solution;
}

namespace lqr_distractor {

inline constexpr double kDt = 0.05;
inline constexpr double kMaxAcceleration = 2.0;  // u_max
inline constexpr double kDistractorDecay = 0.95;
inline constexpr double kPositionWeight = 1.0;
inline constexpr double kVelocityWeight = 0.1;
inline constexpr double kActionWeight = 1.0;
inline constexpr int kMaxEpisodeSteps = 200;

}  // namespace lqr_distractor

struct LqrDistractorState {
  Eigen::VectorXd position;     // p, J
  Eigen::VectorXd velocity;     // v, J
  Eigen::VectorXd distractors;  // d, k
};

// LQR-D task. Observation (2J + k): [p, v, d]. Action (J): a in [-1, 1]^J (the agent's space is the
// native one), clipped. Dynamics: p' = p + dt v, v' = v + dt u_max a, d' = 0.95 d +
// sqrt(1 - 0.95^2) eps with eps ~ N(0, I) from the environment's own noise engine (seeded from the
// reset engine, so a reset seed fixes the whole episode). Reward on the pre-step state:
// -(|p|^2 + 0.1 |v|^2 + |a|^2) with the clipped a. Never terminates; truncates after 200 steps.
// Start: p ~ U(-1, 1)^J, v = 0, d ~ N(0, I).
class LqrDistractor : public CopiesObservation<LqrDistractor> {
 public:
  // The concept's reset(rng, observation) and step(action, observation) (environment.hpp), and
  // the one-argument forms below that return this task's own buffer.
  using CopiesObservation<LqrDistractor>::reset;
  using CopiesObservation<LqrDistractor>::step;
  static constexpr const char* kName = "LqrDistractor";

  LqrDistractor(Index num_integrators, Index num_distractors,
                int max_episode_steps = lqr_distractor::kMaxEpisodeSteps)
      : j_(num_integrators), k_(num_distractors), clock_(kName, max_episode_steps) {
    require(num_integrators > 0, kName, "the number of integrators must be positive");
    require(num_distractors >= 0, kName, "the number of distractors must be non-negative");
    state_.position = Eigen::VectorXd::Zero(j_);
    state_.velocity = Eigen::VectorXd::Zero(j_);
    state_.distractors = Eigen::VectorXd::Zero(k_);
    clipped_ = Eigen::VectorXd::Zero(j_);
    observation_ = Eigen::VectorXd::Zero(2 * j_ + k_);
  }

  // J = 4, k = 56: 64 observation dimensions.
  static LqrDistractor preset_64() { return LqrDistractor(4, 56); }
  // J = 8, k = 240: 256 observation dimensions.
  static LqrDistractor preset_256() { return LqrDistractor(8, 240); }

  Index observation_dim() const { return 2 * j_ + k_; }
  Index action_dim() const { return j_; }
  Index num_integrators() const { return j_; }
  Index num_distractors() const { return k_; }
  int max_episode_steps() const { return clock_.max_steps(); }
  // Only the time limit ends an episode.
  bool can_terminate() const { return false; }
  int elapsed_steps() const { return clock_.elapsed(); }

  // Draws p (J uniforms), then d (k normals), then the seed of the episode's noise engine.
  const Eigen::VectorXd& reset(Rng& rng) {
    clock_.start();
    for (Index i = 0; i < j_; ++i) state_.position[i] = uniform(rng, -1.0, 1.0);
    state_.velocity.setZero();
    for (Index i = 0; i < k_; ++i) state_.distractors[i] = standard_normal(rng);
    noise_.seed(rng());
    write_observation();
    return observation_;
  }

  StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    check_action(kName, action, j_);
    return advance(action);
  }
  // The agent's space and the native one coincide.
  StepResult step_raw(const Eigen::Ref<const Eigen::VectorXd>& action) { return step(action); }

  const LqrDistractorState& state() const { return state_; }
  const Eigen::VectorXd& observation() const { return observation_; }
  // The engine that draws the distractor noise of the current episode.
  Rng& noise_rng() { return noise_; }
  const Rng& noise_rng() const { return noise_; }

  // Starts an episode from `state` (sizes J, J, k) as if `elapsed_steps` had been taken; the noise
  // engine continues as it is.
  const Eigen::VectorXd& set_state(const LqrDistractorState& state, int elapsed_steps = 0) {
    require_shape(kName, "position", state.position, j_, 1);
    require_shape(kName, "velocity", state.velocity, j_, 1);
    require_shape(kName, "distractors", state.distractors, k_, 1);
    clock_.start(elapsed_steps);
    state_.position = state.position;
    state_.velocity = state.velocity;
    state_.distractors = state.distractors;
    write_observation();
    return observation_;
  }

  // The controllable part as an LQR problem in x = [p; v] (2J) and u = a (J), with the reward's
  // weights as costs (reward = -(x'Qx + u'Ru)).
  LqrProblem problem() const {
    using namespace lqr_distractor;
    const Index n = 2 * j_;
    LqrProblem lqr;
    lqr.a = Eigen::MatrixXd::Identity(n, n);
    lqr.a.topRightCorner(j_, j_).diagonal().setConstant(kDt);
    lqr.b = Eigen::MatrixXd::Zero(n, j_);
    lqr.b.bottomRows(j_).diagonal().setConstant(kDt * kMaxAcceleration);
    lqr.q = Eigen::MatrixXd::Zero(n, n);
    lqr.q.diagonal().head(j_).setConstant(kPositionWeight);
    lqr.q.diagonal().tail(j_).setConstant(kVelocityWeight);
    lqr.r = kActionWeight * Eigen::MatrixXd::Identity(j_, j_);
    return lqr;
  }

  // Covariance of the start state x_0 = [p_0; v_0]: diag(I_J / 3, 0).
  Eigen::MatrixXd initial_covariance() const {
    Eigen::MatrixXd sigma = Eigen::MatrixXd::Zero(2 * j_, 2 * j_);
    sigma.diagonal().head(j_).setConstant(1.0 / 3.0);
    return sigma;
  }

  // The Riccati solution over the episode (gains[t] applies at elapsed step t).
  LqrSolution solve() const { return solve_finite_horizon_lqr(problem(), max_episode_steps()); }

  // Expected return of the optimal policy: -tr(P_0 Sigma_0) (J=4: -29.3191, J=8: -58.6381).
  double optimal_expected_return() const {
    return -(solve().cost_to_go * initial_covariance()).trace();
  }

  // Expected return of the zero action: -sum_t tr(Q Sigma_t) with Sigma_{t+1} = A Sigma_t A'
  // (J=4: -266.67, J=8: -533.33).
  double zero_action_expected_return() const {
    const LqrProblem lqr = problem();
    Eigen::MatrixXd sigma = initial_covariance();
    double total = 0.0;
    for (int t = 0; t < max_episode_steps(); ++t) {
      total -= (lqr.q * sigma).trace();
      sigma = lqr.a * sigma * lqr.a.transpose();
    }
    return total;
  }

 private:
  StepResult advance(const Eigen::Ref<const Eigen::VectorXd>& action) {
    using namespace lqr_distractor;
    clock_.require_running();
    for (Index i = 0; i < j_; ++i) clipped_[i] = clip(action[i], -1.0, 1.0);
    const double reward =
        -(kPositionWeight * state_.position.squaredNorm() +
          kVelocityWeight * state_.velocity.squaredNorm() + kActionWeight * clipped_.squaredNorm());
    state_.position += kDt * state_.velocity;
    state_.velocity += (kDt * kMaxAcceleration) * clipped_;
    const double noise_scale = std::sqrt(1.0 - kDistractorDecay * kDistractorDecay);
    for (Index i = 0; i < k_; ++i)
      state_.distractors[i] =
          kDistractorDecay * state_.distractors[i] + noise_scale * standard_normal(noise_);
    write_observation();
    const bool truncated = clock_.advance(false);
    return StepResult{reward, false, truncated};
  }

  void write_observation() {
    observation_.head(j_) = state_.position;
    observation_.segment(j_, j_) = state_.velocity;
    observation_.tail(k_) = state_.distractors;
  }

  Index j_;
  Index k_;
  EpisodeClock clock_;
  LqrDistractorState state_;
  Eigen::VectorXd clipped_;
  Eigen::VectorXd observation_;
  Rng noise_;
};

}  // namespace simba::envs

namespace simba {

// Checkpoint hook (rl/env_checkpoint.hpp): the state that resumes an episode bit for bit.
template <>
struct EnvCheckpoint<envs::LqrDistractor> {
  struct State {
    envs::LqrDistractorState state;
    int elapsed = 0;
    Rng noise;
  };
  static void write(CheckpointWriter& w, const envs::LqrDistractor& env) {
    detail::write_episode_clock(w, env.max_episode_steps(), env.elapsed_steps());
    w.write_u64(static_cast<std::uint64_t>(env.num_integrators()));
    w.write_u64(static_cast<std::uint64_t>(env.num_distractors()));
    detail::write_vector(w, env.state().position);
    detail::write_vector(w, env.state().velocity);
    detail::write_vector(w, env.state().distractors);
    // LqrDistractor exposes its noise engine through a non-const accessor only; this reads it.
    w.write_string(rng_state(env.noise_rng()));
  }
  static State read(SectionReader& r, const envs::LqrDistractor& env) {
    State s;
    s.elapsed = detail::read_episode_clock(r, env.max_episode_steps());
    const std::uint64_t j = r.read_u64(), k = r.read_u64();
    if (j != static_cast<std::uint64_t>(env.num_integrators()) ||
        k != static_cast<std::uint64_t>(env.num_distractors()))
      r.fail("the file's environment has " + std::to_string(j) + " integrators and " +
             std::to_string(k) + " distractors, this one " + std::to_string(env.num_integrators()) +
             " and " + std::to_string(env.num_distractors()));
    s.state.position = detail::read_vector(r, env.num_integrators(), "position");
    s.state.velocity = detail::read_vector(r, env.num_integrators(), "velocity");
    s.state.distractors = detail::read_vector(r, env.num_distractors(), "distractors");
    s.noise = r.read_rng("noise engine");
    return s;
  }
  static void apply(envs::LqrDistractor& env, const State& s) {
    env.set_state(s.state, s.elapsed);
    env.noise_rng() = s.noise;
  }
};

}  // namespace simba
