// Soft Actor-Critic with SimbaV2 networks, as the reference does it (docs/conventions.md:
// #simbav2-update, #simbav2-optimiser-and-schedule, #reward-scaling): distributional critic(s)
// trained by cross-entropy against the C51 projection of the clipped target atoms, plain Adam with
// a linear learning-rate decay, the hyperspherical projection after every optimiser step of the
// online networks, observation RSNorm in double and the reward scaler.
#pragma once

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
#include "simba/rl/c51_losses.hpp"
#include "simba/rl/sac_config.hpp"
#include "simba/rl/sac_losses.hpp"
#include "simba/rl/simbav2_sac_config.hpp"
#include "simba/rl/transition_batch_checks.hpp"
#include "simba/v2/reward_scaler.hpp"
#include "simba/v2/simbav2_networks.hpp"

namespace simba {

// What one update measured, for logging.
struct SimbaV2SacUpdateStats {
  double actor_loss = 0;
  double critic_loss = 0;  // sum over the critics of their cross-entropies
  double temperature_loss = 0;
  double alpha = 0;          // temperature after the update
  double entropy = 0;        // -mean log pi(a~|s) of the actor step
  double q_mean = 0;         // mean expected Q(s, a) over batch and critics, before the critic step
  double learning_rate = 0;  // the rate this update's optimiser steps used
};

// The agent: actor, critic(s), target critic(s), temperature, RSNorm (statistics and
// normalisation in double), reward scaler, three Adam optimisers. Acts in [-1, 1]^A.
// Per environment step a training loop calls, as the reference does: observe_reward() for the
// previous step's reward and done (terminated or truncated), observe() for the observation it
// acts on, act(), then the step's update()s on replayed raw transitions (rewards are scaled
// inside update() with the scaler's current statistics).
// Neither copyable nor movable; hold it by value or in a unique_ptr.
template <typename Scalar = float>
class SimbaV2Sac : public AgentActing<SimbaV2Sac<Scalar>, Scalar, double> {
 public:
  // Acting: observe(), act() and act_batch() (rl/agent_acting.hpp), the RSNorm's statistics and
  // normalisation in double. The action for a raw observation is tanh(mean) when deterministic,
  // else a sample with act_dim standard normal draws from the agent's engine.
  static constexpr ActingNames kActingNames{"SimbaV2Sac::observe", "SimbaV2Sac::act",
                                            "SimbaV2Sac::act_batch"};

  using CriticNet = SimbaV2Critic<Scalar>;

  template <typename Env, typename = decltype(std::declval<const Env&>().can_terminate())>
  SimbaV2Sac(const Env& env, const SimbaV2SacConfig& config) : SimbaV2Sac(task_spec(env), config) {}
  SimbaV2Sac(const TaskSpec& task, const SimbaV2SacConfig& config)
      : SimbaV2Sac(task.observation_dim, task.action_dim, resolve(config, task)) {}

  // Without a task: throws std::invalid_argument if num_critics or gamma is unset.
  SimbaV2Sac(Index obs_dim, Index act_dim, const SimbaV2SacConfig& config)
      : config_(checked(config, obs_dim, act_dim)),
        obs_dim_(obs_dim),
        act_dim_(act_dim),
        rng_(config.seed),
        rsnorm_("rsnorm", obs_dim),
        reward_scaler_(*config_.gamma, config_.reward_g_max),
        actor_(obs_dim, act_dim, config_.actor, rng_),
        actor_opt_(actor_.params(), adam()) {
    for (int i = 0; i < *config_.num_critics; ++i) {
      critics_.push_back(
          std::make_unique<CriticNet>(obs_dim, act_dim, config_.critic, rng_, config_.support));
      targets_.push_back(std::make_unique<CriticNet>(critics_.back()->clone()));
      critic_opts_.push_back(std::make_unique<AdamW<Scalar>>(critics_.back()->params(), adam()));
    }
    log_alpha_id_ = temperature_.declare("log_alpha", 1, 1);
    temperature_.allocate();
    temperature_.values()(0) = static_cast<Scalar>(std::log(config_.initial_temperature));
    temperature_opt_ = std::make_unique<AdamW<Scalar>>(temperature_, adam());
  }
  SimbaV2Sac(const SimbaV2Sac&) = delete;
  SimbaV2Sac& operator=(const SimbaV2Sac&) = delete;

  const SimbaV2SacConfig& config() const { return config_; }
  Index observation_dim() const { return obs_dim_; }
  Index action_dim() const { return act_dim_; }
  double target_entropy() const {
    return -config_.target_entropy_scale * static_cast<double>(act_dim_);
  }
  double alpha() const { return std::exp(static_cast<double>(temperature_.values()(0))); }
  // The schedule's rate at optimiser step count `count` (learning_rate(config(), count)).
  double learning_rate_at(std::int64_t count) const { return learning_rate(config_, count); }

  // One environment step's reward and done (terminated or truncated) into the reward scaler
  // (RewardScaler::observe; std::invalid_argument for a NaN or infinite reward, a done outside
  // [0, 1] or a return whose statistics would overflow, with the scaler unchanged).
  void observe_reward(double reward, double done) { reward_scaler_.observe(reward, done); }
  // Throws exactly what observe_reward(reward, done) would throw, and changes nothing: a training
  // loop that folds the reward in after the step's updates checks it before committing the step.
  void check_reward(double reward, double done) const { reward_scaler_.check(reward, done); }

  // One update on a batch of raw transitions (columns are samples; reward and terminated 1 x B;
  // rewards unscaled: update() scales them with the reward scaler), in the reference's order:
  // (1) actor with the pre-update critic(s) and temperature, Adam step, projection; (2)
  // temperature from the actor step's entropy; (3) critic(s) against the projected target of the
  // updated actor and temperature, Adam step, projection; (4) Polyak update of the target(s),
  // not projected. Each optimiser's step k uses learning_rate_at(k - 1).
  // Every input is checked first (check_transition_batch, rl/transition_batch_checks.hpp): a
  // wrong shape throws std::invalid_argument, a NaN or infinite value or a terminated outside
  // [0, 1] std::domain_error, naming the input and entry, and the agent is unchanged.
  // Also before anything changes, std::domain_error (agent unchanged) for: a temperature alpha
  // that is not finite in Scalar (initial_temperature 1e300 in float; a crafted checkpoint), a
  // normalised observation or a scaled reward (reward / the scaler's denominator) that is not
  // finite in Scalar, naming the entry.
  // A target that becomes non-finite inside the update (the entropy term alpha * log pi(a'|s') of
  // the updated actor and temperature, or the target critics' probabilities) is refused before the
  // projection (critic_loss) with std::domain_error naming the cause and the sample; the actor and
  // temperature steps of that update have then been applied, which the message says, while the
  // critics, the targets and updates() are unchanged.
  // Runs with subnormals flushed to zero (FlushDenormalsScope), as Sac::update.
  SimbaV2SacUpdateStats update(const ConstMatrixRef<Scalar>& obs,
                               const ConstMatrixRef<Scalar>& action,
                               const ConstMatrixRef<Scalar>& reward,
                               const ConstMatrixRef<Scalar>& next_obs,
                               const ConstMatrixRef<Scalar>& terminated) {
    check_transition_batch<Scalar>("SimbaV2Sac::update", obs_dim_, act_dim_, obs, action, reward,
                                   next_obs, terminated);
    const FlushDenormalsScope flush;
    const Index batch = obs.cols();
    // Checks of what the inputs become, before anything changes (the buffers are scratch).
    if (!std::isfinite(static_cast<Scalar>(alpha())))
      throw std::domain_error(
          "SimbaV2Sac::update: the temperature alpha = exp(log_alpha = " +
          number_string(static_cast<double>(temperature_.values()(0))) +
          ") = " + number_string(alpha()) +
          " is not finite in the agent's scalar, so the actor loss and the target's entropy term "
          "would not be; the agent is unchanged");
    normalize_batch(obs, next_obs);
    require_finite_normalized("obs", obs, obs_n_);
    require_finite_normalized("next_obs", next_obs, next_n_);
    scale_rewards(reward);
    if (!reward_s_.allFinite())
      for (Index j = 0; j < batch; ++j)
        if (!std::isfinite(reward_s_(0, j)))
          throw std::domain_error("SimbaV2Sac::update: reward(0, " + std::to_string(j) +
                                  ") = " + number_string(static_cast<double>(reward(0, j))) +
                                  " divided by the reward scaler's denominator " +
                                  number_string(reward_scaler_.denominator()) +
                                  " is not finite in the agent's scalar; the agent is unchanged");
    noise_.resize(act_dim_, batch);
    next_noise_.resize(act_dim_, batch);
    fill_standard_normal(noise_, rng_);
    fill_standard_normal(next_noise_, rng_);

    SimbaV2SacUpdateStats stats;
    stats.learning_rate = learning_rate_at(actor_opt_.step_count());
    stats.actor_loss = update_actor(obs_n_, noise_);
    stats.entropy = -static_cast<double>(actor_.log_prob().mean());
    stats.temperature_loss = update_temperature(stats.entropy);
    stats.alpha = alpha();
    try {
      stats.critic_loss =
          update_critics(obs_n_, action, reward_s_, next_n_, terminated, next_noise_);
    } catch (const std::domain_error& e) {
      throw std::domain_error(
          std::string("SimbaV2Sac::update: this update's actor and temperature steps were applied "
                      "(committed); its critic and target steps were not and updates() is "
                      "unchanged: ") +
          e.what());
    }
    stats.q_mean = q_mean_;
    update_targets();
    ++updates_;
    return stats;
  }
  template <typename Batch>
  SimbaV2SacUpdateStats update(const Batch& b) {
    return update(b.obs, b.action, b.reward, b.next_obs, b.terminated);
  }

  // --- The stages of update(), in its order, for tests and custom schedules. Inputs are
  // normalised observations and scaled rewards.

  // Actor loss, Adam step at the scheduled rate, projection. Returns the loss.
  double update_actor(const ConstMatrixRef<Scalar>& obs_n, const ConstMatrixRef<Scalar>& noise) {
    actor_.params().zero_grad();
    const double loss = actor_loss(obs_n, noise, true);
    step(actor_opt_);
    actor_.project();
    return loss;
  }
  // Temperature loss and Adam step for the entropy estimate of the actor step.
  double update_temperature(double entropy) {
    temperature_.zero_grad();
    const double loss = temperature_loss(entropy, true);
    step(*temperature_opt_);
    return loss;
  }
  // Critic loss, Adam step of every critic, projection of every critic. Returns the loss.
  double update_critics(const ConstMatrixRef<Scalar>& obs_n, const ConstMatrixRef<Scalar>& action,
                        const ConstMatrixRef<Scalar>& reward_scaled,
                        const ConstMatrixRef<Scalar>& next_n,
                        const ConstMatrixRef<Scalar>& terminated,
                        const ConstMatrixRef<Scalar>& next_noise) {
    for (auto& c : critics_) c->params().zero_grad();
    const double loss =
        critic_loss(obs_n, action, reward_scaled, next_n, terminated, next_noise, true);
    for (std::size_t i = 0; i < critics_.size(); ++i) {
      step(*critic_opts_[i]);
      critics_[i]->project();
    }
    return loss;
  }
  void update_targets() {
    for (std::size_t i = 0; i < critics_.size(); ++i)
      targets_[i]->params().polyak_update_from(critics_[i]->params(),
                                               static_cast<Scalar>(config_.tau));
  }

  // mean(alpha * log pi(a~|s) - Q(s, a~)) (SAC's actor loss), Q the expected value of the online
  // critic (the lower of two: fold_lower), a~ the actor's sample with `noise`. With `accumulate`,
  // adds the gradient into the actor's gradients only (the critics' are untouched).
  double actor_loss(const ConstMatrixRef<Scalar>& obs_n, const ConstMatrixRef<Scalar>& noise,
                    bool accumulate) {
    const Index batch = obs_n.cols();
    const Matrix<Scalar>& a = actor_.forward(obs_n, noise);
    critic_in_.resize(obs_dim_ + act_dim_, batch);
    critic_in_.topRows(obs_dim_) = obs_n;
    critic_in_.bottomRows(act_dim_) = a;
    for (std::size_t i = 0; i < critics_.size(); ++i) {
      critics_[i]->forward(critic_in_);
      fold_lower<Scalar>(critics_[i]->q(), static_cast<int>(i), min_q_, argmin_);
    }
    // sac_actor_loss's value and gradients, written out: its mean over a Ref is summed in order,
    // this one over the Matrix vectorised, and the logged loss keeps the latter's rounding.
    const auto alpha_s = static_cast<Scalar>(alpha());
    const Scalar loss = (alpha_s * actor_.log_prob() - min_q_).mean();
    if (accumulate) {
      const Scalar inv_b = Scalar(1) / static_cast<Scalar>(batch);
      d_action_.setZero(act_dim_, batch);
      zero_log_p_.setZero(config_.support.atoms, batch);
      d_q_.resize(1, batch);
      for (std::size_t i = 0; i < critics_.size(); ++i) {
        for (Index j = 0; j < batch; ++j)
          d_q_(0, j) = argmin_(0, j) == static_cast<int>(i) ? -inv_b : Scalar(0);
        d_action_ +=
            critics_[i]->backward(zero_log_p_, d_q_, GradMode::kInputOnly).bottomRows(act_dim_);
      }
      d_log_prob_.setConstant(1, batch, alpha_s * inv_b);
      actor_.backward(d_action_, d_log_prob_);
    }
    return static_cast<double>(loss);
  }

  // alpha * (H - H_target) (sac_temperature_loss); its gradient wrt log_alpha is the same value.
  double temperature_loss(double entropy, bool accumulate) {
    double d_log_alpha = 0;
    const double loss = sac_temperature_loss(alpha(), entropy, target_entropy(), &d_log_alpha);
    if (accumulate) temperature_.grads()(0) += static_cast<Scalar>(d_log_alpha);
    return loss;
  }

  // sum_i CE(projected target, log-softmax of critic i at (s, a)) (categorical_cross_entropy).
  // The target: a' = the actor's sample at s' with `next_noise`; per sample the target critic
  // with the lower expected Q at (s', a') (ties: the first; fold_lower_categorical) gives the
  // probabilities p, projected with the atoms
  // clip(r + gamma (1 - terminated) (z - alpha log pi(a'|s')), v_min, v_max)
  // (project_categorical); rl/c51_losses.hpp lists the steps. With `accumulate`, adds the gradients
  // into the critics' gradients. Before projecting, std::domain_error ("SimbaV2Sac::critic_loss:
  // ...") naming the cause and the sample when the entropy term, a scaled reward or the chosen
  // target probabilities are not finite; the critics are then unchanged.
  double critic_loss(const ConstMatrixRef<Scalar>& obs_n, const ConstMatrixRef<Scalar>& action,
                     const ConstMatrixRef<Scalar>& reward_scaled,
                     const ConstMatrixRef<Scalar>& next_n, const ConstMatrixRef<Scalar>& terminated,
                     const ConstMatrixRef<Scalar>& next_noise, bool accumulate) {
    const Index batch = obs_n.cols();
    const Index atoms = config_.support.atoms;
    const Matrix<Scalar>& next_a = actor_.forward(next_n, next_noise);
    const auto alpha_s = static_cast<Scalar>(alpha());
    entropy_term_ = alpha_s * actor_.log_prob();
    critic_in_.resize(obs_dim_ + act_dim_, batch);
    critic_in_.topRows(obs_dim_) = next_n;
    critic_in_.bottomRows(act_dim_) = next_a;
    for (std::size_t i = 0; i < targets_.size(); ++i) {
      CriticNet& target = *targets_[i];
      target.forward(critic_in_);
      fold_lower_categorical<Scalar>(target.q(), target.probs(), static_cast<int>(i), min_q_,
                                     argmin_, target_probs_);
    }
    check_target_inputs(reward_scaled, alpha_s);
    projected_.resize(atoms, batch);
    project_categorical<Scalar>(config_.support, target_probs_, reward_scaled, terminated,
                                entropy_term_, *config_.gamma, projected_);

    critic_in_.topRows(obs_dim_) = obs_n;
    critic_in_.bottomRows(act_dim_) = action;
    double loss = 0, q_sum = 0;
    zero_q_.setZero(1, batch);
    for (auto& c : critics_) {
      const Matrix<Scalar>& log_p = c->forward(critic_in_);
      loss +=
          categorical_cross_entropy<Scalar>(projected_, log_p, accumulate ? &d_log_p_ : nullptr);
      q_sum += static_cast<double>(c->q().sum());
      if (accumulate) c->backward(d_log_p_, zero_q_);
    }
    q_mean_ = q_sum / static_cast<double>(batch * static_cast<Index>(critics_.size()));
    return loss;
  }

  // RSNorm (in double) of obs and next_obs into normalized_obs(), normalized_next_obs().
  void normalize_batch(const ConstMatrixRef<Scalar>& obs, const ConstMatrixRef<Scalar>& next_obs) {
    raw_d_ = obs.template cast<double>();
    obs_n_ = rsnorm_.forward(raw_d_).template cast<Scalar>();
    raw_d_ = next_obs.template cast<double>();
    next_n_ = rsnorm_.forward(raw_d_).template cast<Scalar>();
  }
  // The reward scaler's scale of each reward (in double) into scaled_reward().
  void scale_rewards(const ConstMatrixRef<Scalar>& reward) {
    reward_s_.resize(1, reward.cols());
    const double d = reward_scaler_.denominator();
    for (Index j = 0; j < reward.cols(); ++j)
      reward_s_(0, j) = static_cast<Scalar>(static_cast<double>(reward(0, j)) / d);
  }
  const Matrix<Scalar>& normalized_obs() const { return obs_n_; }
  const Matrix<Scalar>& normalized_next_obs() const { return next_n_; }
  const Matrix<Scalar>& scaled_reward() const { return reward_s_; }
  const Matrix<Scalar>& noise() const { return noise_; }
  const Matrix<Scalar>& next_noise() const { return next_noise_; }
  // The projected target distribution (atoms x B) of the last critic_loss().
  const Matrix<Scalar>& projected_target() const { return projected_; }

  // --- State, for checkpoints and inspection.
  SimbaV2Actor<Scalar>& actor() { return actor_; }
  const SimbaV2Actor<Scalar>& actor() const { return actor_; }
  int num_critics() const { return static_cast<int>(critics_.size()); }
  CriticNet& critic(int i) { return *critics_.at(static_cast<std::size_t>(i)); }
  const CriticNet& critic(int i) const { return *critics_.at(static_cast<std::size_t>(i)); }
  CriticNet& target_critic(int i) { return *targets_.at(static_cast<std::size_t>(i)); }
  const CriticNet& target_critic(int i) const { return *targets_.at(static_cast<std::size_t>(i)); }
  AdamW<Scalar>& actor_optimizer() { return actor_opt_; }
  const AdamW<Scalar>& actor_optimizer() const { return actor_opt_; }
  AdamW<Scalar>& critic_optimizer(int i) { return *critic_opts_.at(static_cast<std::size_t>(i)); }
  const AdamW<Scalar>& critic_optimizer(int i) const {
    return *critic_opts_.at(static_cast<std::size_t>(i));
  }
  ParameterStore<Scalar>& temperature() { return temperature_; }
  const ParameterStore<Scalar>& temperature() const { return temperature_; }
  AdamW<Scalar>& temperature_optimizer() { return *temperature_opt_; }
  const AdamW<Scalar>& temperature_optimizer() const { return *temperature_opt_; }
  RunningNorm<double>& rsnorm() { return rsnorm_; }
  const RunningNorm<double>& rsnorm() const { return rsnorm_; }
  RewardScaler& reward_scaler() { return reward_scaler_; }
  const RewardScaler& reward_scaler() const { return reward_scaler_; }
  Rng& rng() { return rng_; }
  const Rng& rng() const { return rng_; }
  std::int64_t updates() const { return updates_; }
  void set_updates(std::int64_t n) { updates_ = n; }

 private:
  static const SimbaV2SacConfig& checked(const SimbaV2SacConfig& c, Index obs_dim, Index act_dim) {
    validate(c);
    require(obs_dim > 0 && act_dim > 0, "SimbaV2Sac",
            "observation and action dimensions must be positive");
    require(c.num_critics.has_value(), "SimbaV2Sac",
            "SimbaV2SacConfig.num_critics is unset and no task is given: construct the agent "
            "from its environment (2 critics where the task can terminate, else 1), or set it");
    require(c.gamma.has_value(), "SimbaV2Sac",
            "SimbaV2SacConfig.gamma is unset and no task is given: construct the agent from its "
            "environment (discount_heuristic of the episode length), or set it");
    return c;
  }
  AdamWConfig adam() const {
    AdamWConfig c;
    c.lr = config_.lr_init;
    c.beta1 = config_.adam_beta1;
    c.beta2 = config_.adam_beta2;
    c.eps = config_.adam_eps;
    c.weight_decay = 0.0;
    return c;
  }
  // One optimiser step at the schedule's rate for its step count (the step about to be taken is
  // step_count() + 1, so it uses the rate at step_count()).
  void step(AdamW<Scalar>& opt) {
    opt.set_lr(learning_rate_at(opt.step_count()));
    opt.step();
  }

  friend class AgentActing<SimbaV2Sac<Scalar>, Scalar, double>;
  // AgentActing's step: normalises in double and converts (normalize_for_acting), then runs the
  // actor (tanh_policy_action) in acting buffers.
  template <typename Obs>
  const Matrix<Scalar>& act_checked(const Eigen::MatrixBase<Obs>& obs, bool deterministic) {
    return this->tanh_policy_action(actor_, this->normalize_for_acting(obs), deterministic, rng_);
  }

  // update()'s check of a normalised batch (raw: the input, normalized: its RSNorm image).
  void require_finite_normalized(const char* what, const ConstMatrixRef<Scalar>& raw,
                                 const Matrix<Scalar>& normalized) const {
    if (normalized.allFinite()) return;
    for (Index j = 0; j < normalized.cols(); ++j)
      for (Index i = 0; i < normalized.rows(); ++i)
        if (!std::isfinite(normalized(i, j)))
          throw std::domain_error(
              std::string("SimbaV2Sac::update: ") + what + "(" + std::to_string(i) + ", " +
              std::to_string(j) + ") = " + number_string(static_cast<double>(raw(i, j))) +
              " normalised by the RSNorm statistics (mean " + number_string(rsnorm_.mean()(i)) +
              ", var " + number_string(rsnorm_.var()(i)) +
              ") is not finite in the agent's scalar; the agent is unchanged");
  }

  // critic_loss()'s check of the projection's inputs: entropy_term_ and target_probs_ (computed
  // with alpha_s) and the scaled rewards. Builds a message only when one is not finite.
  void check_target_inputs(const ConstMatrixRef<Scalar>& reward_scaled, Scalar alpha_s) const {
    if (entropy_term_.allFinite() && target_probs_.allFinite() && reward_scaled.allFinite()) return;
    const auto fail = [](const std::string& cause) {
      throw std::domain_error("SimbaV2Sac::critic_loss: " + cause +
                              "; nothing was projected, the critics are unchanged");
    };
    if (!std::isfinite(alpha_s))
      fail(
          "the target's entropy term alpha * log pi(a'|s') is not finite: the temperature alpha "
          "= exp(log_alpha = " +
          number_string(static_cast<double>(temperature_.values()(0))) +
          ") = " + number_string(alpha()) + " is not finite in the agent's scalar");
    for (Index j = 0; j < entropy_term_.cols(); ++j)
      if (!std::isfinite(entropy_term_(0, j))) {
        const auto log_p = static_cast<double>(actor_.log_prob()(0, j));
        fail("the target's entropy term alpha * log pi(a'|s') of sample " + std::to_string(j) +
             " is " + number_string(static_cast<double>(entropy_term_(0, j))) +
             " (alpha = " + number_string(static_cast<double>(alpha_s)) +
             ", log pi(a'|s') = " + number_string(log_p) + "): " +
             (std::isfinite(log_p) ? "the product overflows the agent's scalar"
                                   : "the actor's log-probability is not finite (its parameters "
                                     "are not)"));
      }
    for (Index j = 0; j < reward_scaled.cols(); ++j)
      if (!std::isfinite(reward_scaled(0, j)))
        fail("the scaled reward(0, " + std::to_string(j) + ") is not finite (" +
             number_string(static_cast<double>(reward_scaled(0, j))) + ")");
    for (Index j = 0; j < target_probs_.cols(); ++j)
      if (!target_probs_.col(j).allFinite())
        fail("the target critic's probabilities for sample " + std::to_string(j) +
             " are not finite (its parameters are not)");
  }

  SimbaV2SacConfig config_;
  Index obs_dim_, act_dim_;
  Rng rng_;
  RunningNorm<double> rsnorm_;
  RewardScaler reward_scaler_;
  SimbaV2Actor<Scalar> actor_;
  AdamW<Scalar> actor_opt_;
  std::vector<std::unique_ptr<CriticNet>> critics_, targets_;
  std::vector<std::unique_ptr<AdamW<Scalar>>> critic_opts_;
  ParameterStore<Scalar> temperature_;
  typename ParameterStore<Scalar>::Id log_alpha_id_{};
  std::unique_ptr<AdamW<Scalar>> temperature_opt_;
  std::int64_t updates_ = 0;
  double q_mean_ = 0;

  Eigen::MatrixXd raw_d_;
  Matrix<Scalar> obs_n_, next_n_, reward_s_, noise_, next_noise_, critic_in_, min_q_, entropy_term_,
      target_probs_, projected_, d_log_p_, zero_q_, zero_log_p_, d_q_, d_action_, d_log_prob_;
  Eigen::Matrix<int, 1, Eigen::Dynamic> argmin_;
};

}  // namespace simba
