// Soft Actor-Critic with SimBa networks (docs/conventions.md#sac-with-simba, #update-order).
#pragma once

#include <cmath>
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
#include "simba/rl/networks.hpp"
#include "simba/rl/sac_config.hpp"
#include "simba/rl/sac_losses.hpp"
#include "simba/rl/transition_batch_checks.hpp"

namespace simba {

// What one update measured, for logging.
struct SacUpdateStats {
  double actor_loss = 0;
  double critic_loss = 0;
  double temperature_loss = 0;
  double alpha = 0;    // temperature after the update
  double entropy = 0;  // -mean log pi(a~|s) of the actor step
  double q_mean = 0;   // mean Q(s, a) over the batch and critics, before the critic step
};

// The agent: actor, critic(s), target critic(s), temperature, the shared RSNorm and the
// optimisers. Acts in [-1, 1]^A. Observations arrive raw: observe() updates the RSNorm statistics
// (once per environment step), act() and update() normalise with the current statistics.
// Neither copyable nor movable (the networks own their parameter stores); hold it by value or in a
// unique_ptr.
//
// Construction resolves the configuration (sac_config.hpp): from an environment or a TaskSpec,
// unset fields take the paper's task-dependent values; from bare dimensions, num_critics and gamma
// must be set. config() returns the resolved configuration, every field set.
template <typename Scalar = float>
class Sac : public AgentActing<Sac<Scalar>, Scalar> {
 public:
  // Acting: observe(), act() and act_batch() (rl/agent_acting.hpp). The action for a raw
  // observation is tanh(mean) when deterministic, else a sample drawn with the agent's random
  // engine (act_dim standard normal draws).
  static constexpr ActingNames kActingNames{"Sac::observe", "Sac::act", "Sac::act_batch"};

  // For any type of the environment concept (only its sizes and task facts are read).
  template <typename Env, typename = decltype(std::declval<const Env&>().can_terminate())>
  Sac(const Env& env, const SacConfig& config) : Sac(task_spec(env), config) {}

  Sac(const TaskSpec& task, const SacConfig& config)
      : Sac(task.observation_dim, task.action_dim, resolve(config, task)) {}

  // Without a task: throws std::invalid_argument if num_critics or gamma is unset.
  Sac(Index obs_dim, Index act_dim, const SacConfig& config)
      : config_(checked(config, obs_dim, act_dim)),
        obs_dim_(obs_dim),
        act_dim_(act_dim),
        rng_(config.seed),
        rsnorm_("rsnorm", obs_dim),
        actor_(obs_dim, act_dim, config.actor, rng_),
        actor_opt_(actor_.params(), adamw(config.actor_lr, config.actor_weight_decay)) {
    for (int i = 0; i < *config_.num_critics; ++i) {
      critics_.push_back(std::make_unique<Critic<Scalar>>(obs_dim, act_dim, config.critic, rng_));
      targets_.push_back(std::make_unique<Critic<Scalar>>(critics_.back()->clone()));
      // Earlier versions built each target as a second, freshly initialised critic before copying
      // the values in; drawing that initialisation (and dropping it) keeps the agent's random
      // stream, hence every published run and seed, exactly as it was.
      const Critic<Scalar> previous_target_draws(obs_dim, act_dim, config.critic, rng_);
      static_cast<void>(previous_target_draws);
      critic_opts_.push_back(std::make_unique<AdamW<Scalar>>(
          critics_.back()->params(), adamw(config.critic_lr, config.critic_weight_decay)));
    }
    log_alpha_id_ = temperature_.declare("log_alpha", 1, 1);
    temperature_.allocate();
    temperature_.values()(0) = static_cast<Scalar>(std::log(config.initial_temperature));
    temperature_opt_ =
        std::make_unique<AdamW<Scalar>>(temperature_, adamw(config.temperature_lr, 0.0));
  }
  Sac(const Sac&) = delete;
  Sac& operator=(const Sac&) = delete;

  const SacConfig& config() const { return config_; }
  Index observation_dim() const { return obs_dim_; }
  Index action_dim() const { return act_dim_; }
  double target_entropy() const {
    return -config_.target_entropy_scale * static_cast<double>(act_dim_);
  }
  double alpha() const { return std::exp(static_cast<double>(temperature_.values()(0))); }

  // One SAC update on one batch of raw transitions, in the paper's order: (1) actor with the
  // pre-update critic, (2) temperature, (3) critic with targets from the updated actor and
  // temperature, (4) Polyak update of the target critic. Columns are samples; reward and
  // terminated are 1 x B. Only `terminated` stops bootstrapping.
  // Every input is checked before anything changes: a wrong shape throws std::invalid_argument, a
  // NaN or infinite value (or a `terminated` outside [0, 1]) std::domain_error naming the input,
  // and the agent is then exactly as before (parameters, optimiser states, temperature, random
  // engine, update count). Finite inputs so large that the losses overflow Scalar are not caught.
  // Runs with subnormal numbers flushed to zero (FlushDenormalsScope, core/denormals.hpp) and
  // restores the caller's floating-point state on return.
  SacUpdateStats update(const ConstMatrixRef<Scalar>& obs, const ConstMatrixRef<Scalar>& action,
                        const ConstMatrixRef<Scalar>& reward,
                        const ConstMatrixRef<Scalar>& next_obs,
                        const ConstMatrixRef<Scalar>& terminated) {
    const Index batch = obs.cols();
    check_transition_batch<Scalar>("Sac::update", obs_dim_, act_dim_, obs, action, reward, next_obs,
                                   terminated);
    // The whole update (forward, backward, optimisers) flushes subnormals: see core/denormals.hpp.
    const FlushDenormalsScope flush;
    normalize_batch(obs, next_obs);
    noise_.resize(act_dim_, batch);
    next_noise_.resize(act_dim_, batch);
    fill_standard_normal(noise_, rng_);
    fill_standard_normal(next_noise_, rng_);

    SacUpdateStats stats;
    actor_.params().zero_grad();
    stats.actor_loss = actor_loss(obs_n_, noise_, true);
    actor_opt_.step();
    stats.entropy = -static_cast<double>(actor_.log_prob().mean());

    temperature_.zero_grad();
    stats.temperature_loss = temperature_loss(stats.entropy, true);
    temperature_opt_->step();
    stats.alpha = alpha();

    for (auto& c : critics_) c->params().zero_grad();
    stats.critic_loss = critic_loss(obs_n_, action, reward, next_n_, terminated, next_noise_, true);
    stats.q_mean = static_cast<double>(q_.mean());
    for (auto& opt : critic_opts_) opt->step();

    update_targets();
    ++updates_;
    return stats;
  }

  // The same, for any batch type with obs, action, reward, next_obs and terminated members.
  template <typename Batch>
  SacUpdateStats update(const Batch& b) {
    return update(b.obs, b.action, b.reward, b.next_obs, b.terminated);
  }

  // --- The three losses, exposed for tests and for custom update schedules. Inputs are
  // normalised observations. With `accumulate`, each adds its gradient into its own parameters'
  // gradient vector only (the actor loss never touches the critics' gradients).

  // mean(alpha * log pi(a~|s) - min_i Q_i(s, a~)), a~ = actor sample with the given noise.
  double actor_loss(const ConstMatrixRef<Scalar>& obs_n, const ConstMatrixRef<Scalar>& noise,
                    bool accumulate) {
    const Index batch = obs_n.cols();
    const Matrix<Scalar>& a = actor_.forward(obs_n, noise);
    critic_in_.resize(obs_dim_ + act_dim_, batch);
    critic_in_.topRows(obs_dim_) = obs_n;
    critic_in_.bottomRows(act_dim_) = a;
    min_q_from(critics_, critic_in_);
    const auto alpha_s = static_cast<Scalar>(alpha());
    Scalar d_min_q = 0;
    const Scalar loss = sac_actor_loss<Scalar>(actor_.log_prob(), min_q_, alpha_s,
                                               accumulate ? &d_log_prob_ : nullptr, &d_min_q);
    if (accumulate) {
      d_action_.setZero(act_dim_, batch);
      for (std::size_t i = 0; i < critics_.size(); ++i) {
        d_q_.resize(1, batch);
        for (Index j = 0; j < batch; ++j)
          d_q_(0, j) = argmin_(0, j) == static_cast<int>(i) ? d_min_q : Scalar(0);
        d_action_ += critics_[i]->backward(d_q_, GradMode::kInputOnly).bottomRows(act_dim_);
      }
      actor_.backward(d_action_, d_log_prob_);
    }
    return static_cast<double>(loss);
  }

  // log_alpha's loss alpha * (H - H_target), H the (constant) entropy estimate of the actor step.
  double temperature_loss(double entropy, bool accumulate) {
    double d_log_alpha = 0;
    const double loss = sac_temperature_loss(alpha(), entropy, target_entropy(), &d_log_alpha);
    if (accumulate) temperature_.grads()(0) += static_cast<Scalar>(d_log_alpha);
    return loss;
  }

  // sum_i mean((Q_i(s, a) - y)^2), y = r + gamma (1 - terminated) (min_i Q_targ_i(s', a') -
  // alpha log pi(a'|s')), a' = actor sample at s' with the given noise; y is a constant.
  double critic_loss(const ConstMatrixRef<Scalar>& obs_n, const ConstMatrixRef<Scalar>& action,
                     const ConstMatrixRef<Scalar>& reward, const ConstMatrixRef<Scalar>& next_n,
                     const ConstMatrixRef<Scalar>& terminated,
                     const ConstMatrixRef<Scalar>& next_noise, bool accumulate) {
    const Index batch = obs_n.cols();
    const Matrix<Scalar>& next_a = actor_.forward(next_n, next_noise);
    critic_in_.resize(obs_dim_ + act_dim_, batch);
    critic_in_.topRows(obs_dim_) = next_n;
    critic_in_.bottomRows(act_dim_) = next_a;
    min_q_from(targets_, critic_in_, /*train=*/false);
    soft_td_target<Scalar>(reward, terminated, min_q_, actor_.log_prob(),
                           static_cast<Scalar>(alpha()), static_cast<Scalar>(*config_.gamma),
                           target_);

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

  void update_targets() {
    for (std::size_t i = 0; i < critics_.size(); ++i)
      targets_[i]->params().polyak_update_from(critics_[i]->params(),
                                               static_cast<Scalar>(config_.tau));
  }

  // Normalises obs and next_obs with the current RSNorm statistics into normalized_obs() and
  // normalized_next_obs().
  void normalize_batch(const ConstMatrixRef<Scalar>& obs, const ConstMatrixRef<Scalar>& next_obs) {
    obs_n_ = rsnorm_.forward(obs);
    next_n_ = rsnorm_.forward(next_obs);
  }
  const Matrix<Scalar>& normalized_obs() const { return obs_n_; }
  const Matrix<Scalar>& normalized_next_obs() const { return next_n_; }
  // The target y (1 x B) of the last critic_loss() (and so of the last update()).
  const Matrix<Scalar>& critic_target() const { return target_; }

  // --- State, for checkpoints and inspection.
  Actor<Scalar>& actor() { return actor_; }
  const Actor<Scalar>& actor() const { return actor_; }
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
  ParameterStore<Scalar>& temperature() { return temperature_; }
  const ParameterStore<Scalar>& temperature() const { return temperature_; }
  AdamW<Scalar>& temperature_optimizer() { return *temperature_opt_; }
  const AdamW<Scalar>& temperature_optimizer() const { return *temperature_opt_; }
  RunningNorm<Scalar>& rsnorm() { return rsnorm_; }
  const RunningNorm<Scalar>& rsnorm() const { return rsnorm_; }
  Rng& rng() { return rng_; }
  const Rng& rng() const { return rng_; }
  std::int64_t updates() const { return updates_; }
  void set_updates(std::int64_t n) { updates_ = n; }

 private:
  static const SacConfig& checked(const SacConfig& c, Index obs_dim, Index act_dim) {
    validate(c);
    require(obs_dim > 0 && act_dim > 0, "Sac",
            "observation and action dimensions must be positive");
    const auto require_set = [](bool set, const char* field, const char* rule) {
      require(set, "Sac",
              std::string("SacConfig.") + field +
                  " is unset and no task is given: construct the agent from its environment, "
                  "Sac(env, config), for the paper's choice (" +
                  rule + "), or set it");
    };
    require_set(c.num_critics.has_value(), "num_critics",
                "2 critics where the task can terminate, else 1");
    require_set(c.gamma.has_value(), "gamma", "discount_heuristic of the episode length");
    return c;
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

  friend class AgentActing<Sac<Scalar>, Scalar>;
  // AgentActing's step: normalises (normalize_for_acting) and runs the actor
  // (tanh_policy_action) in acting buffers, so a steady-state call allocates nothing.
  template <typename Obs>
  const Matrix<Scalar>& act_checked(const Eigen::MatrixBase<Obs>& obs, bool deterministic) {
    return this->tanh_policy_action(actor_, this->normalize_for_acting(obs), deterministic, rng_);
  }

  // min_q_ (1 x B) = min over networks of their forward on x; argmin_ records which one.
  // train = false (the target critics, never back-propagated): infer(), bit-identical to
  // forward() without its training caches (no Linear input copies, no LayerNorm caches).
  void min_q_from(std::vector<std::unique_ptr<Critic<Scalar>>>& nets, const Matrix<Scalar>& x,
                  bool train = true) {
    const auto run = [&](Critic<Scalar>& net) -> const Matrix<Scalar>& {
      return train ? net.forward(x) : net.infer(x);
    };
    for (std::size_t i = 0; i < nets.size(); ++i)
      fold_lower<Scalar>(run(*nets[i]), static_cast<int>(i), min_q_, argmin_);
  }

  SacConfig config_;
  Index obs_dim_, act_dim_;
  Rng rng_;
  RunningNorm<Scalar> rsnorm_;
  Actor<Scalar> actor_;
  AdamW<Scalar> actor_opt_;
  std::vector<std::unique_ptr<Critic<Scalar>>> critics_, targets_;
  std::vector<std::unique_ptr<AdamW<Scalar>>> critic_opts_;
  ParameterStore<Scalar> temperature_;
  typename ParameterStore<Scalar>::Id log_alpha_id_{};
  std::unique_ptr<AdamW<Scalar>> temperature_opt_;
  std::int64_t updates_ = 0;

  // Update-time buffers, resized only when the batch size changes.
  Matrix<Scalar> obs_n_, next_n_, noise_, next_noise_, critic_in_, min_q_, target_, q_, d_q_,
      d_action_, d_log_prob_;
  Eigen::Matrix<int, 1, Eigen::Dynamic> argmin_;
};

}  // namespace simba
