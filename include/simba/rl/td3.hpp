// TD3 (Fujimoto et al. 2018) with SimBa networks, and DDPG as a configuration of it
// (td3_config.hpp, ddpg_config()).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/denormals.hpp"
#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/optim/adamw.hpp"
#include "simba/rl/agent_acting.hpp"
#include "simba/rl/deterministic_actor.hpp"
#include "simba/rl/networks.hpp"
#include "simba/rl/sac_config.hpp"
#include "simba/rl/sac_losses.hpp"
#include "simba/rl/td3_config.hpp"
#include "simba/rl/td3_losses.hpp"
#include "simba/rl/transition_batch_checks.hpp"

namespace simba {

// What one update measured, for logging.
struct Td3UpdateStats {
  double critic_loss = 0;
  double q_mean = 0;           // mean Q(s, a) over the batch and critics, before the critic step
  bool actor_updated = false;  // this update was a policy update (every policy_delay-th)
  double actor_loss = 0;       // -mean Q_1(s, pi(s)) when actor_updated, else 0
};

// The agent: a deterministic actor and its target, num_critics critics and their targets, the
// shared RSNorm and the AdamW optimisers. Acts in [-1, 1]^A. Observations arrive raw: observe()
// updates the RSNorm statistics (once per environment step), act() and update() normalise with
// the current statistics, as Sac does. Neither copyable nor movable; hold it by value or in a
// unique_ptr.
//
// One update on one batch, in TD3's order:
//   (1) critics: y = r + gamma (1 - terminated) min_i Q_targ_i(s', a'), with
//       a' = clip(pi_targ(s') + clip(target_noise * N(0, 1), -c, c), -1, 1), and the loss
//       sum_i mean((Q_i(s, a) - y)^2); one AdamW step per critic;
//   (2) on every policy_delay-th update (counting this one): the actor loss -mean Q_1(s, pi(s))
//       with the just-updated critic 1, one AdamW step of the actor, then the Polyak update of
//       the target actor and of every target critic.
// Only `terminated` stops bootstrapping.
template <typename Scalar = float>
class Td3 : public AgentActing<Td3<Scalar>, Scalar> {
 public:
  // Acting: observe(), act() and act_batch() (rl/agent_acting.hpp). The action for a raw
  // observation is pi(s) when deterministic, else clip(pi(s) + exploration_noise * N(0, 1), -1, 1)
  // with act_dim draws from the agent's engine.
  static constexpr ActingNames kActingNames{"Td3::observe", "Td3::act", "Td3::act_batch"};

  // For any type of the environment concept: an unset gamma takes SAC's heuristic of the
  // episode length.
  template <typename Env, typename = decltype(std::declval<const Env&>().can_terminate())>
  Td3(const Env& env, const Td3Config& config)
      : Td3(static_cast<Index>(env.observation_dim()), static_cast<Index>(env.action_dim()),
            resolve(config, task_spec(env))) {}

  // Without a task: throws std::invalid_argument if gamma is unset.
  Td3(Index obs_dim, Index act_dim, const Td3Config& config)
      : config_(checked(config, obs_dim, act_dim)),
        obs_dim_(obs_dim),
        act_dim_(act_dim),
        rng_(config.seed),
        rsnorm_("rsnorm", obs_dim),
        actor_(obs_dim, act_dim, config.actor, rng_),
        target_actor_(actor_.clone()),
        actor_opt_(actor_.params(), adamw(config.actor_lr, config.actor_weight_decay)) {
    for (int i = 0; i < config_.num_critics; ++i) {
      critics_.push_back(std::make_unique<Critic<Scalar>>(obs_dim, act_dim, config.critic, rng_));
      targets_.push_back(std::make_unique<Critic<Scalar>>(critics_.back()->clone()));
      critic_opts_.push_back(std::make_unique<AdamW<Scalar>>(
          critics_.back()->params(), adamw(config.critic_lr, config.critic_weight_decay)));
    }
  }
  Td3(const Td3&) = delete;
  Td3& operator=(const Td3&) = delete;

  const Td3Config& config() const { return config_; }
  Index observation_dim() const { return obs_dim_; }
  Index action_dim() const { return act_dim_; }

  // One update on one batch of raw transitions (see the class comment). Columns are samples;
  // reward and terminated are 1 x B. Every input is checked before anything changes: a wrong
  // shape throws std::invalid_argument, a NaN or infinite value (or a `terminated` outside [0, 1])
  // std::domain_error naming the input, and the agent is then exactly as before.
  Td3UpdateStats update(const ConstMatrixRef<Scalar>& obs, const ConstMatrixRef<Scalar>& action,
                        const ConstMatrixRef<Scalar>& reward,
                        const ConstMatrixRef<Scalar>& next_obs,
                        const ConstMatrixRef<Scalar>& terminated) {
    check_transition_batch<Scalar>("Td3::update", obs_dim_, act_dim_, obs, action, reward, next_obs,
                                   terminated);
    const FlushDenormalsScope flush;
    obs_n_ = rsnorm_.forward(obs);
    next_n_ = rsnorm_.forward(next_obs);
    sample_target_noise(obs.cols(), target_noise_);

    Td3UpdateStats stats;
    for (auto& c : critics_) c->params().zero_grad();
    stats.critic_loss =
        critic_loss(obs_n_, action, reward, next_n_, terminated, target_noise_, true);
    stats.q_mean = static_cast<double>(q_.mean());
    for (auto& opt : critic_opts_) opt->step();
    ++updates_;

    if (updates_ % config_.policy_delay == 0) {
      actor_.params().zero_grad();
      stats.actor_loss = actor_loss(obs_n_, true);
      actor_opt_.step();
      update_targets();
      stats.actor_updated = true;
      ++actor_updates_;
    }
    return stats;
  }

  // The same, for any batch type with obs, action, reward, next_obs and terminated members.
  template <typename Batch>
  Td3UpdateStats update(const Batch& b) {
    return update(b.obs, b.action, b.reward, b.next_obs, b.terminated);
  }

  // --- The pieces of an update, exposed for tests and custom schedules. Inputs are normalised
  // observations. With `accumulate`, each loss adds its gradient into its own networks'
  // gradient vectors only (the actor loss never touches the critics' gradients).

  // Target policy smoothing noise (act_dim x batch): clip(target_noise * N(0, 1), -c, c), drawn
  // column by column from the agent's engine; zero, with no draws, when target_noise is 0.
  // (simba::sample_target_noise, rl/td3_losses.hpp.)
  void sample_target_noise(Index batch, Matrix<Scalar>& noise) {
    noise.resize(act_dim_, batch);
    simba::sample_target_noise<Scalar>(config_.target_noise, config_.target_noise_clip, rng_,
                                       noise);
  }

  // sum_i mean((Q_i(s, a) - y)^2) (mse_critic_loss), y = r + gamma (1 - terminated)
  // min_i Q_targ_i(s', a') (td_target), a' = clip(pi_targ(s') + target_noise, -1, 1)
  // (smoothed_target_action) with the given (already clipped) noise; y is a constant.
  double critic_loss(const ConstMatrixRef<Scalar>& obs_n, const ConstMatrixRef<Scalar>& action,
                     const ConstMatrixRef<Scalar>& reward, const ConstMatrixRef<Scalar>& next_n,
                     const ConstMatrixRef<Scalar>& terminated,
                     const ConstMatrixRef<Scalar>& target_noise, bool accumulate) {
    const Index batch = obs_n.cols();
    critic_in_.resize(obs_dim_ + act_dim_, batch);
    critic_in_.topRows(obs_dim_) = next_n;
    smoothed_target_action<Scalar>(target_actor_.infer(next_n), target_noise,
                                   critic_in_.bottomRows(act_dim_));
    min_q_ = targets_[0]->infer(critic_in_);
    for (std::size_t i = 1; i < targets_.size(); ++i)
      min_q_ = min_q_.cwiseMin(targets_[i]->infer(critic_in_));
    td_target<Scalar>(reward, terminated, min_q_, static_cast<Scalar>(*config_.gamma), target_);

    critic_in_.topRows(obs_dim_) = obs_n;
    critic_in_.bottomRows(act_dim_) = action;
    q_.resize(static_cast<Index>(critics_.size()), batch);
    double loss = 0;
    for (std::size_t i = 0; i < critics_.size(); ++i) {
      // The critic's own (contiguous) output: a row of q_ would bind to a copy.
      const Matrix<Scalar>& q = critics_[i]->forward(critic_in_);
      q_.row(static_cast<Index>(i)) = q;
      loss += mse_critic_loss<Scalar>(q, target_, accumulate ? &d_q_ : nullptr);
      if (accumulate) critics_[i]->backward(d_q_);
    }
    return loss;
  }

  // -mean Q_1(s, pi(s)) (deterministic_actor_loss; TD3 and DDPG both use the first critic).
  double actor_loss(const ConstMatrixRef<Scalar>& obs_n, bool accumulate) {
    const Index batch = obs_n.cols();
    const Matrix<Scalar>& a = actor_.forward(obs_n);
    critic_in_.resize(obs_dim_ + act_dim_, batch);
    critic_in_.topRows(obs_dim_) = obs_n;
    critic_in_.bottomRows(act_dim_) = a;
    const Scalar loss = deterministic_actor_loss<Scalar>(critics_[0]->forward(critic_in_),
                                                         accumulate ? &d_q_ : nullptr);
    if (accumulate) {
      d_action_ = critics_[0]->backward(d_q_, GradMode::kInputOnly).bottomRows(act_dim_);
      actor_.backward(d_action_);
    }
    return static_cast<double>(loss);
  }

  // Polyak update of the target actor and every target critic.
  void update_targets() {
    const auto tau = static_cast<Scalar>(config_.tau);
    target_actor_.params().polyak_update_from(actor_.params(), tau);
    for (std::size_t i = 0; i < critics_.size(); ++i)
      targets_[i]->params().polyak_update_from(critics_[i]->params(), tau);
  }

  const Matrix<Scalar>& normalized_obs() const { return obs_n_; }
  const Matrix<Scalar>& normalized_next_obs() const { return next_n_; }
  // The target y (1 x B) and smoothing noise of the last critic_loss() / update().
  const Matrix<Scalar>& critic_target() const { return target_; }
  const Matrix<Scalar>& last_target_noise() const { return target_noise_; }

  // --- State, for checkpoints and inspection.
  DeterministicActor<Scalar>& actor() { return actor_; }
  const DeterministicActor<Scalar>& actor() const { return actor_; }
  DeterministicActor<Scalar>& target_actor() { return target_actor_; }
  const DeterministicActor<Scalar>& target_actor() const { return target_actor_; }
  int num_critics() const { return static_cast<int>(critics_.size()); }
  Critic<Scalar>& critic(int i) { return *critics_.at(static_cast<std::size_t>(i)); }
  const Critic<Scalar>& critic(int i) const { return *critics_.at(static_cast<std::size_t>(i)); }
  Critic<Scalar>& target_critic(int i) { return *targets_.at(static_cast<std::size_t>(i)); }
  const Critic<Scalar>& target_critic(int i) const {
    return *targets_.at(static_cast<std::size_t>(i));
  }
  AdamW<Scalar>& actor_optimizer() { return actor_opt_; }
  const AdamW<Scalar>& actor_optimizer() const { return actor_opt_; }
  AdamW<Scalar>& critic_optimizer(int i) { return *critic_opts_.at(static_cast<std::size_t>(i)); }
  const AdamW<Scalar>& critic_optimizer(int i) const {
    return *critic_opts_.at(static_cast<std::size_t>(i));
  }
  RunningNorm<Scalar>& rsnorm() { return rsnorm_; }
  const RunningNorm<Scalar>& rsnorm() const { return rsnorm_; }
  Rng& rng() { return rng_; }
  const Rng& rng() const { return rng_; }
  // Critic updates so far; the policy updates are those with updates() % policy_delay == 0.
  std::int64_t updates() const { return updates_; }
  std::int64_t actor_updates() const { return actor_updates_; }
  void set_updates(std::int64_t critic_updates, std::int64_t actor_updates) {
    updates_ = critic_updates;
    actor_updates_ = actor_updates;
  }

 private:
  static const Td3Config& checked(const Td3Config& c, Index obs_dim, Index act_dim) {
    return detail::checked_agent_config(c, obs_dim, act_dim, "Td3",
                                        "the paper's discount heuristic");
  }
  AdamWConfig adamw(double lr, double wd) const {
    AdamWConfig c;
    c.lr = lr;
    c.beta1 = config_.adam_beta1;
    c.beta2 = config_.adam_beta2;
    c.eps = config_.adam_eps;
    c.weight_decay = wd;
    return c;
  }

  friend class AgentActing<Td3<Scalar>, Scalar>;
  // AgentActing's step: normalises (normalize_for_acting), runs the actor and checks its actions,
  // then (stochastic) adds exploration_noise times one noise column per observation (drawn column
  // by column) and clips to [-1, 1]. Returns a buffer of the agent or the actor (act_dim x N);
  // allocation-free once N has been seen.
  template <typename Obs>
  const Matrix<Scalar>& act_checked(const Eigen::MatrixBase<Obs>& obs, bool deterministic) {
    const Matrix<Scalar>& a = actor_.infer(this->normalize_for_acting(obs));
    if (!a.allFinite()) this->throw_non_finite_action();
    if (deterministic) return a;
    Matrix<Scalar>& noise = this->act_noise_;
    noise.resize(act_dim_, obs.cols());
    fill_standard_normal(noise, rng_);
    const auto sigma = static_cast<Scalar>(config_.exploration_noise);
    act_out_.resize(act_dim_, obs.cols());
    act_out_ = (a.array() + sigma * noise.array()).max(Scalar(-1)).min(Scalar(1)).matrix();
    return act_out_;
  }

  Td3Config config_;
  Index obs_dim_, act_dim_;
  Rng rng_;
  RunningNorm<Scalar> rsnorm_;
  DeterministicActor<Scalar> actor_, target_actor_;
  AdamW<Scalar> actor_opt_;
  std::vector<std::unique_ptr<Critic<Scalar>>> critics_, targets_;
  std::vector<std::unique_ptr<AdamW<Scalar>>> critic_opts_;
  std::int64_t updates_ = 0, actor_updates_ = 0;

  // The stochastic actions of act() and act_batch(), resized only when N changes.
  Matrix<Scalar> act_out_;
  Matrix<Scalar> obs_n_, next_n_, target_noise_, critic_in_, min_q_, target_, q_, d_q_, d_action_;
};

}  // namespace simba
