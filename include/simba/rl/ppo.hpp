// PPO with the clipped surrogate (Schulman et al. 2017) and SimBa or MLP networks.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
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
#include "simba/rl/gae.hpp"
#include "simba/rl/networks.hpp"
#include "simba/rl/ppo_actor.hpp"
#include "simba/rl/ppo_config.hpp"
#include "simba/rl/ppo_losses.hpp"
#include "simba/rl/sac_config.hpp"
#include "simba/rl/vector_env.hpp"

namespace simba {

// The losses of one minibatch (minibatch_loss) and their diagnostics.
struct PpoLosses {
  double policy_loss = 0;    // -mean(min(ratio A, clip(ratio) A))
  double value_loss = 0;     // 0.5 mean((V - R)^2), or its clipped form
  double entropy = 0;        // the Gaussian's entropy (the same for every state)
  double clip_fraction = 0;  // fraction of samples whose ratio lies outside the clip range
  double approx_kl = 0;      // mean((ratio - 1) - log ratio), the k3 estimator of KL(old, new)
};

// Means over the minibatches of one update(), and the pre-clipping gradient norms.
struct PpoUpdateStats {
  double policy_loss = 0, value_loss = 0, entropy = 0, clip_fraction = 0, approx_kl = 0;
  double actor_grad_norm = 0, critic_grad_norm = 0;
  Index minibatches = 0;
};

// The agent: a PpoActor (Gaussian over unsquashed actions, state-independent log-std), a value
// network (Critic with no action input: V(s)), their AdamW optimisers and the RSNorm shared by
// both. Neither copyable nor movable.
//
// Training is collect() then update(), alternately:
//   collect(venv) runs config.rollout_steps lockstep steps of config.num_envs environments,
//     sampling a = mean + std * N(0, 1) from the agent's engine (one column of draws per step),
//     sending clip(a, -1, 1) to the environments and storing the unclipped a, its log-probability,
//     V(s), reward * reward_scale, terminated and done; then GAE (gae.hpp) with V(final
//     observation) for truncated steps and V(current observation) after the last step.
//   update() runs `epochs` passes; each pass draws a permutation of the rollout's columns from the
//     agent's engine (Fisher-Yates) and cuts it into minibatches; on each: minibatch_loss with
//     accumulation, each network's gradient rescaled to global norm <= max_grad_norm, one AdamW
//     step of each network. Only then are the rollout's observations folded into the RSNorm
//     statistics, so the normalisation the log-probabilities were recorded with is the one the
//     ratio is computed with. With lr_anneal_steps both learning rates are first set to the
//     annealed value (ppo_config.hpp).
// The loss of one minibatch (M samples, normalised observations):
//   L = -mean_j min(r_j A_j, clip(r_j, 1 - e, 1 + e) A_j) - entropy_coef * H + L_V,
//   r_j = exp(log pi(a_j | s_j) - old_log_prob_j), A normalised over the minibatch when
//   normalize_advantage (and M > 1) with the unbiased std, L_V = 0.5 mean((V - R)^2), or with
//   value_clip c: 0.5 mean(max((V - R)^2, (V_old + clip(V - V_old, -c, c) - R)^2)); with
//   mean_bound_coef k the policy loss also has k mean_j sum_i max(|mean_ij| - 1, 0)^2.
//   Where the two surrogate terms tie the unclipped one's gradient is taken.
// act() and collect() allocate nothing once a batch size has been seen; update() allocates
// nothing in steady state (buffers are sized at construction).
template <typename Scalar = float>
class Ppo {
 public:
  template <typename Env, typename = decltype(std::declval<const Env&>().can_terminate())>
  Ppo(const Env& env, const PpoConfig& config)
      : Ppo(static_cast<Index>(env.observation_dim()), static_cast<Index>(env.action_dim()),
            resolve(config, task_spec(env))) {}

  // Without a task: throws std::invalid_argument if gamma is unset.
  Ppo(Index obs_dim, Index act_dim, const PpoConfig& config)
      : config_(checked(config, obs_dim, act_dim)),
        obs_dim_(obs_dim),
        act_dim_(act_dim),
        rng_(config.seed),
        rsnorm_("rsnorm", obs_dim),
        actor_(obs_dim, act_dim, config.actor, config.init_log_std, rng_),
        critic_(obs_dim, 0, config.critic, rng_),
        actor_opt_(actor_.params(), adamw(config.actor_lr)),
        critic_opt_(critic_.params(), adamw(config.critic_lr)) {
    const Index n = config_.num_envs, cols = n * config_.rollout_steps, m = config_.minibatch_size;
    obs_.setZero(obs_dim, cols);
    actions_.setZero(act_dim, cols);
    log_prob_.setZero(1, cols);
    values_.setZero(1, cols);
    next_values_.setZero(1, cols);
    rewards_.setZero(1, cols);
    terminated_.setZero(1, cols);
    done_.setZero(1, cols);
    advantages_.setZero(n, config_.rollout_steps);
    returns_.setZero(n, config_.rollout_steps);
    perm_.resize(static_cast<std::size_t>(cols));
    step_obs_.setZero(obs_dim, n);
    step_mean_.setZero(act_dim, n);
    step_noise_.setZero(act_dim, n);
    step_std_.setZero(act_dim);
    step_action_.setZero(act_dim, n);
    mb_obs_.setZero(obs_dim, m);
    mb_action_.setZero(act_dim, m);
    mb_old_log_prob_.setZero(1, m);
    mb_adv_.setZero(1, m);
    mb_returns_.setZero(1, m);
    mb_old_values_.setZero(1, m);
    reserve_loss_buffers(m);
  }
  Ppo(const Ppo&) = delete;
  Ppo& operator=(const Ppo&) = delete;

  const PpoConfig& config() const { return config_; }
  Index observation_dim() const { return obs_dim_; }
  Index action_dim() const { return act_dim_; }

  // An action in [-1, 1]^A for one raw observation: clip(mean, -1, 1) when deterministic, else
  // clip(mean + std * N(0, 1), -1, 1) with act_dim draws from the agent's engine. Does not change
  // the RSNorm statistics. A non-finite observation throws std::domain_error, nothing changed.
  // A non-finite action from a finite observation (the networks' state is bad: non-finite
  // parameters or log-std) throws std::domain_error, nothing changed (the engine is restored).
  Eigen::VectorXd act(const Eigen::Ref<const Eigen::VectorXd>& obs, bool deterministic) {
    Eigen::VectorXd action(act_dim_);
    act(obs, deterministic, action);
    return action;
  }
  void act(const Eigen::Ref<const Eigen::VectorXd>& obs, bool deterministic,
           Eigen::Ref<Eigen::VectorXd> action) {
    require_shape("Ppo::act", "observation", obs.rows(), obs.cols(), obs_dim_, 1);
    require_shape("Ppo::act", "action", action.rows(), action.cols(), act_dim_, 1);
    act_obs_.resize(obs_dim_, 1);
    act_obs_ = obs.template cast<Scalar>();
    if (!act_obs_.allFinite())
      throw std::domain_error(
          "Ppo::act: observation contains NaN or infinite values (or values beyond the range of "
          "the agent's scalar); nothing changed");
    act_out_.resize(act_dim_, 1);
    act_out_ = actor_.infer_mean(rsnorm_.infer(act_obs_));
    if (!deterministic) {
      act_noise_.resize(act_dim_, 1);
      const Rng before = rng_;
      fill_standard_normal(act_noise_, rng_);
      act_out_.array() += actor_.log_std().array().exp() * act_noise_.array();
      if (!act_out_.allFinite()) rng_ = before;
    }
    // (Clipping would pass a NaN on: std::max(NaN, -1) is NaN.)
    if (!act_out_.allFinite())
      throw std::domain_error(
          "Ppo::act: the actor produced a non-finite action (" +
          number_string(static_cast<double>(first_non_finite(act_out_))) +
          ") from a finite observation: the networks' state is bad (non-finite parameters or "
          "log-std); nothing changed");
    action = act_out_.template cast<double>().cwiseMax(-1.0).cwiseMin(1.0);
  }

  // Collects one rollout (see the class comment) from `venv`, resetting it first if it has not
  // been. Throws std::invalid_argument, before stepping, if venv's number of environments or
  // dimensions differ from the configuration, and if an observation is not finite; and
  // std::domain_error naming the environment and the rollout step when an environment returns a
  // reward that is not finite in Scalar (after reward_scale), or when the actor or the value
  // network produces a non-finite action or value (the networks' state is bad; no environment is
  // stepped with such an action). Whatever throws (the environments' own exceptions included),
  // the rollout is incomplete (update() refuses it until a complete collect()) and steps(),
  // updates() and the agent's engine are as before the call; the environments have advanced.
  template <typename Env>
  void collect(VectorEnv<Env>& venv) {
    const Index n = config_.num_envs, steps = config_.rollout_steps;
    // (No message is built unless it throws: collect() must not allocate.)
    if (venv.num_envs() != n)
      throw std::invalid_argument("Ppo::collect: the vector environment has " +
                                  std::to_string(venv.num_envs()) +
                                  " environments, PpoConfig.num_envs is " + std::to_string(n));
    require(venv.observation_dim() == obs_dim_ && venv.action_dim() == act_dim_, "Ppo::collect",
            "the environments' observation/action dimensions differ from the agent's");
    if (!venv.started()) venv.reset();
    rollout_ready_ = false;
    const Rng rng_before = rng_;
    try {
      collect_steps(venv);
    } catch (...) {
      rng_ = rng_before;
      throw;
    }
    steps_ += n * steps;
    rollout_ready_ = true;
  }

 private:
  // collect()'s rollout and GAE; steps_ and rollout_ready_ are collect()'s to commit.
  template <typename Env>
  void collect_steps(VectorEnv<Env>& venv) {
    const Index n = config_.num_envs, steps = config_.rollout_steps;
    const Scalar half_log_2pi = Scalar(0.5 * std::log(2.0 * 3.14159265358979323846));
    const Scalar log_std_sum = actor_.log_std().sum();
    const auto scale = static_cast<Scalar>(config_.reward_scale);
    for (Index t = 0; t < steps; ++t) {
      const Index c0 = t * n;
      load_observations(venv.observations());
      obs_.middleCols(c0, n) = step_obs_;
      const Matrix<Scalar>& obs_n = rsnorm_.infer(step_obs_);
      step_mean_ = actor_.infer_mean(obs_n);
      values_.middleCols(c0, n) = critic_.infer(obs_n);
      require_finite_from_networks("value", "value network", values_.middleCols(c0, n), t);
      fill_standard_normal(step_noise_, rng_);
      step_std_ = actor_.log_std().col(0).array().exp().matrix();
      step_action_.array() =
          step_mean_.array() + (step_noise_.array().colwise() * step_std_.array());
      require_finite_from_networks("action", "actor", step_action_, t);
      actions_.middleCols(c0, n) = step_action_;
      log_prob_.middleCols(c0, n) =
          (Scalar(-0.5) * step_noise_.array().square()).matrix().colwise().sum();
      log_prob_.middleCols(c0, n).array() -=
          log_std_sum + static_cast<Scalar>(act_dim_) * half_log_2pi;
      env_action_ = step_action_.template cast<double>().cwiseMax(-1.0).cwiseMin(1.0);
      venv.step(env_action_);
      bool any_truncated = false;
      for (Index i = 0; i < n; ++i) {
        rewards_(0, c0 + i) = static_cast<Scalar>(venv.rewards()(0, i)) * scale;
        if (!std::isfinite(rewards_(0, c0 + i)))
          throw std::domain_error("Ppo::collect: environment " + std::to_string(i) +
                                  " returned a reward that is not finite in the agent's scalar (" +
                                  number_string(venv.rewards()(0, i)) + ", times reward_scale " +
                                  number_string(config_.reward_scale) + ") at rollout step " +
                                  std::to_string(t) + " of " + std::to_string(steps) + "; " +
                                  kIncompleteRollout);
        const bool term = venv.terminated()(0, i) != 0, trunc = venv.truncated()(0, i) != 0;
        terminated_(0, c0 + i) = term ? Scalar(1) : Scalar(0);
        done_(0, c0 + i) = term || trunc ? Scalar(1) : Scalar(0);
        next_values_(0, c0 + i) = 0;
        any_truncated = any_truncated || (trunc && !term);
      }
      if (any_truncated) {
        load_observations(venv.final_observations());
        const Matrix<Scalar>& v = critic_.infer(rsnorm_.infer(step_obs_));
        require_finite_from_networks("value", "value network", v, t);
        for (Index i = 0; i < n; ++i)
          if (done_(0, c0 + i) != 0 && terminated_(0, c0 + i) == 0)
            next_values_(0, c0 + i) = v(0, i);
      }
    }
    load_observations(venv.observations());
    const Matrix<Scalar>& last = critic_.infer(rsnorm_.infer(step_obs_));
    require_finite_from_networks("value", "value network", last, steps);
    for (Index t = 0; t < steps; ++t)
      for (Index i = 0; i < n; ++i) {
        const Index c = t * n + i;
        if (done_(0, c) != 0) continue;
        next_values_(0, c) = t + 1 < steps ? values_(0, c + n) : last(0, i);
      }
    using ConstMap = Eigen::Map<const Matrix<Scalar>>;
    compute_gae<Scalar>(ConstMap(rewards_.data(), n, steps), ConstMap(values_.data(), n, steps),
                        ConstMap(next_values_.data(), n, steps),
                        ConstMap(terminated_.data(), n, steps), ConstMap(done_.data(), n, steps),
                        *config_.gamma, config_.gae_lambda, advantages_, returns_);
  }

  // The tail of collect()'s messages.
  static constexpr const char* kIncompleteRollout =
      "the rollout is incomplete (collect again before update()), steps(), updates() and the "
      "agent's engine are as before the call";

  // collect()'s check of what the networks produced at rollout step t (one column per
  // environment): std::domain_error naming the environment unless every entry is finite.
  template <typename Derived>
  void require_finite_from_networks(const char* what, const char* network,
                                    const Eigen::MatrixBase<Derived>& m, Index t) const {
    if (m.allFinite()) return;
    for (Index i = 0; i < m.cols(); ++i)
      if (!m.col(i).allFinite())
        throw std::domain_error(
            std::string("Ppo::collect: the ") + network + " produced a non-finite " + what + " (" +
            number_string(static_cast<double>(first_non_finite(m.col(i)))) + ") for environment " +
            std::to_string(i) + " at rollout step " + std::to_string(t) + " of " +
            std::to_string(config_.rollout_steps) +
            ": the networks' state is bad (non-finite parameters or log-std); " +
            kIncompleteRollout);
  }
  // The first (column-major) entry of m that is not finite (m has one).
  template <typename Derived>
  static typename Derived::Scalar first_non_finite(const Eigen::MatrixBase<Derived>& m) {
    for (Index j = 0; j < m.cols(); ++j)
      for (Index i = 0; i < m.rows(); ++i)
        if (!std::isfinite(m(i, j))) return m(i, j);
    return 0;
  }

 public:
  // The PPO update on the last collected rollout (see the class comment). Throws std::logic_error
  // unless a complete rollout has been collected since the last update.
  PpoUpdateStats update() {
    if (!rollout_ready_)
      throw std::logic_error("Ppo::update: no complete rollout; call collect() first");
    // The rollout's observations are folded into the RSNorm statistics after the optimiser
    // steps: check first that they can be (RunningNorm::check_update), so that nothing changes
    // when they cannot.
    try {
      rsnorm_.check_update(obs_);
    } catch (const std::domain_error& e) {
      throw std::domain_error(std::string("Ppo::update: the rollout's observations cannot be "
                                          "folded into the RSNorm statistics (") +
                              e.what() + "); nothing changed, the rollout is kept");
    }
    const FlushDenormalsScope flush;
    if (config_.lr_anneal_steps > 0) {
      const std::int64_t before = steps_ - obs_.cols();  // the steps before this rollout
      const double frac = std::max(
          0.0, 1.0 - static_cast<double>(before) / static_cast<double>(config_.lr_anneal_steps));
      actor_opt_.set_lr(config_.actor_lr * frac);
      critic_opt_.set_lr(config_.critic_lr * frac);
    }
    const Index cols = obs_.cols(), m = config_.minibatch_size;
    const Scalar* adv = advantages_.data();
    const Scalar* ret = returns_.data();
    PpoUpdateStats stats;
    for (Index epoch = 0; epoch < config_.epochs; ++epoch) {
      for (std::size_t i = perm_.size(); i-- > 0;) perm_[i] = static_cast<Index>(i);
      for (std::size_t i = perm_.size() - 1; i > 0; --i) {
        const auto j = static_cast<std::size_t>(uniform01(rng_) * static_cast<double>(i + 1));
        std::swap(perm_[i], perm_[std::min(j, i)]);
      }
      for (Index start = 0; start < cols; start += m) {
        for (Index k = 0; k < m; ++k) {
          const Index c = perm_[static_cast<std::size_t>(start + k)];
          mb_obs_.col(k) = obs_.col(c);
          mb_action_.col(k) = actions_.col(c);
          mb_old_log_prob_(0, k) = log_prob_(0, c);
          mb_adv_(0, k) = adv[c];
          mb_returns_(0, k) = ret[c];
          mb_old_values_(0, k) = values_(0, c);
        }
        actor_.params().zero_grad();
        critic_.params().zero_grad();
        const PpoLosses l = minibatch_loss(rsnorm_.forward(mb_obs_), mb_action_, mb_old_log_prob_,
                                           mb_adv_, mb_returns_, mb_old_values_, true);
        stats.actor_grad_norm += clip_grad_norm(actor_.params());
        stats.critic_grad_norm += clip_grad_norm(critic_.params());
        actor_opt_.step();
        critic_opt_.step();
        stats.policy_loss += l.policy_loss;
        stats.value_loss += l.value_loss;
        stats.entropy += l.entropy;
        stats.clip_fraction += l.clip_fraction;
        stats.approx_kl += l.approx_kl;
        ++stats.minibatches;
      }
    }
    const auto k = static_cast<double>(stats.minibatches);
    for (double* v : {&stats.policy_loss, &stats.value_loss, &stats.entropy, &stats.clip_fraction,
                      &stats.approx_kl, &stats.actor_grad_norm, &stats.critic_grad_norm})
      *v /= k;
    rsnorm_.update(obs_);
    rollout_ready_ = false;
    ++updates_;
    return stats;
  }

  // --- The pieces of an update, exposed for tests.

  // The minibatch loss of the class comment on normalised observations (obs_dim x M), actions
  // (act_dim x M) and 1 x M old log-probabilities, advantages (raw: normalised here when
  // configured), value targets and old values. With `accumulate`, adds the gradients of the total
  // loss into the actor's and the critic's gradient vectors. Throws std::invalid_argument for
  // mismatched shapes or an empty batch.
  PpoLosses minibatch_loss(const ConstMatrixRef<Scalar>& obs_n,
                           const ConstMatrixRef<Scalar>& action,
                           const ConstMatrixRef<Scalar>& old_log_prob,
                           const ConstMatrixRef<Scalar>& advantage,
                           const ConstMatrixRef<Scalar>& returns,
                           const ConstMatrixRef<Scalar>& old_value, bool accumulate) {
    static const std::string where = "Ppo::minibatch_loss";  // built once: no allocation
    const Index b = obs_n.cols();
    require(b > 0, where, "empty batch");
    require_shape(where, "obs", obs_n, obs_dim_, kAnyDim);
    require_shape(where, "action", action, act_dim_, b);
    require_shape(where, "old_log_prob", old_log_prob, 1, b);
    require_shape(where, "advantage", advantage, 1, b);
    require_shape(where, "returns", returns, 1, b);
    require_shape(where, "old_value", old_value, 1, b);
    reserve_loss_buffers(b);
    const Scalar half_log_2pi = Scalar(0.5 * std::log(2.0 * 3.14159265358979323846));
    PpoLosses out;

    // Policy.
    const Matrix<Scalar>& mean = actor_.forward(obs_n);
    inv_std_ = (-actor_.log_std().col(0).array()).exp().matrix();
    u_.array() = (action - mean).array().colwise() * inv_std_.array();
    const Scalar log_std_sum = actor_.log_std().sum();
    logp_ = (Scalar(-0.5) * u_.array().square()).matrix().colwise().sum();
    logp_.array() -= log_std_sum + static_cast<Scalar>(act_dim_) * half_log_2pi;
    if (config_.normalize_advantage)
      normalize_advantages<Scalar>(advantage, norm_adv_);
    else
      norm_adv_ = advantage;
    const PpoSurrogate surrogate =
        ppo_clipped_surrogate<Scalar>(logp_, old_log_prob, norm_adv_, config_.clip_range, &d_logp_);
    const double entropy =
        static_cast<double>(log_std_sum) +
        static_cast<double>(act_dim_) * (0.5 + static_cast<double>(half_log_2pi));
    out.policy_loss = surrogate.loss;
    out.entropy = entropy;
    out.clip_fraction = surrogate.clip_fraction;
    out.approx_kl = surrogate.approx_kl;
    if (accumulate)  // dlogp/dmean = u / std, dlogp/dlog_std = u^2 - 1, dH/dlog_std = 1.
      d_mean_.array() =
          (u_.array().rowwise() * d_logp_.row(0).array()).colwise() * inv_std_.array();
    // The mean's bound loss (ppo_config.hpp), kept with the policy loss; its gradient is added.
    if (config_.mean_bound_coef > 0)
      out.policy_loss +=
          mean_bound_loss<Scalar>(mean, config_.mean_bound_coef, accumulate ? &d_mean_ : nullptr);
    if (accumulate) {
      d_log_std_ = ((u_.array().square() - Scalar(1)).rowwise() * d_logp_.row(0).array())
                       .matrix()
                       .rowwise()
                       .sum();
      d_log_std_.array() -= static_cast<Scalar>(config_.entropy_coef);
      actor_.backward(d_mean_, d_log_std_);
    }

    // Value.
    const Matrix<Scalar>& v = critic_.forward(obs_n);
    out.value_loss = ppo_value_loss<Scalar>(v, returns, old_value, config_.value_clip, &d_v_);
    if (accumulate) critic_.backward(d_v_);
    return out;
  }

  // Rescales the store's gradient to global L2 norm max_grad_norm when it is larger (grad *=
  // max / (norm + 1e-6), as torch's clip_grad_norm_); returns the norm before. No-op when
  // max_grad_norm is 0.
  double clip_grad_norm(ParameterStore<Scalar>& store) const {
    const double norm = static_cast<double>(store.grads().norm());
    if (config_.max_grad_norm > 0 && norm > config_.max_grad_norm)
      store.grads() *= static_cast<Scalar>(config_.max_grad_norm / (norm + 1e-6));
    return norm;
  }

  // --- The rollout of the last collect(): 1 x (T N) rows, column t N + i for step t of
  // environment i; advantages and returns N x T (the same memory order).
  const Matrix<Scalar>& rollout_observations() const { return obs_; }
  const Matrix<Scalar>& rollout_actions() const { return actions_; }
  const Matrix<Scalar>& rollout_log_prob() const { return log_prob_; }
  const Matrix<Scalar>& rollout_values() const { return values_; }
  const Matrix<Scalar>& rollout_next_values() const { return next_values_; }
  const Matrix<Scalar>& rollout_rewards() const { return rewards_; }
  const Matrix<Scalar>& rollout_terminated() const { return terminated_; }
  const Matrix<Scalar>& rollout_done() const { return done_; }
  const Matrix<Scalar>& advantages() const { return advantages_; }
  const Matrix<Scalar>& returns() const { return returns_; }
  bool rollout_ready() const { return rollout_ready_; }
  // Forgets the collected rollout (update() then needs a new collect()).
  void discard_rollout() { rollout_ready_ = false; }

  // --- State, for checkpoints and inspection.
  PpoActor<Scalar>& actor() { return actor_; }
  const PpoActor<Scalar>& actor() const { return actor_; }
  Critic<Scalar>& critic() { return critic_; }
  const Critic<Scalar>& critic() const { return critic_; }
  AdamW<Scalar>& actor_optimizer() { return actor_opt_; }
  const AdamW<Scalar>& actor_optimizer() const { return actor_opt_; }
  AdamW<Scalar>& critic_optimizer() { return critic_opt_; }
  const AdamW<Scalar>& critic_optimizer() const { return critic_opt_; }
  RunningNorm<Scalar>& rsnorm() { return rsnorm_; }
  const RunningNorm<Scalar>& rsnorm() const { return rsnorm_; }
  Rng& rng() { return rng_; }
  const Rng& rng() const { return rng_; }
  // update() calls so far and environment steps collected so far (all environments).
  std::int64_t updates() const { return updates_; }
  std::int64_t steps() const { return steps_; }
  void set_counters(std::int64_t updates, std::int64_t steps) {
    updates_ = updates;
    steps_ = steps;
  }

 private:
  static const PpoConfig& checked(const PpoConfig& c, Index obs_dim, Index act_dim) {
    return detail::checked_agent_config(c, obs_dim, act_dim, "Ppo", "the discount heuristic");
  }
  AdamWConfig adamw(double lr) const {
    AdamWConfig c;
    c.lr = lr;
    c.beta1 = config_.adam_beta1;
    c.beta2 = config_.adam_beta2;
    c.eps = config_.adam_eps;
    c.weight_decay = config_.weight_decay;
    return c;
  }
  void reserve_loss_buffers(Index b) {
    u_.resize(act_dim_, b);
    d_mean_.resize(act_dim_, b);
    logp_.resize(1, b);
    norm_adv_.resize(1, b);
    d_logp_.resize(1, b);
    d_v_.resize(1, b);
    inv_std_.resize(act_dim_);
    d_log_std_.resize(act_dim_, 1);
  }
  void load_observations(const Eigen::MatrixXd& obs) {
    step_obs_ = obs.template cast<Scalar>();
    require(step_obs_.allFinite(), "Ppo::collect",
            "an observation contains NaN or infinite values (or values beyond the range of the "
            "agent's scalar); the rollout is incomplete");
  }

  PpoConfig config_;
  Index obs_dim_, act_dim_;
  Rng rng_;
  RunningNorm<Scalar> rsnorm_;
  PpoActor<Scalar> actor_;
  Critic<Scalar> critic_;
  AdamW<Scalar> actor_opt_, critic_opt_;
  std::int64_t updates_ = 0, steps_ = 0;
  bool rollout_ready_ = false;

  Matrix<Scalar> obs_, actions_, log_prob_, values_, next_values_, rewards_, terminated_, done_;
  Matrix<Scalar> advantages_, returns_;
  std::vector<Index> perm_;
  Matrix<Scalar> step_obs_, step_mean_, step_noise_, step_action_;
  Eigen::MatrixXd env_action_;
  Matrix<Scalar> mb_obs_, mb_action_, mb_old_log_prob_, mb_adv_, mb_returns_, mb_old_values_;
  Matrix<Scalar> u_, d_mean_, logp_, norm_adv_, d_logp_, d_v_, d_log_std_;
  Vector<Scalar> inv_std_, step_std_;
  Matrix<Scalar> act_obs_, act_out_, act_noise_;
};

}  // namespace simba
