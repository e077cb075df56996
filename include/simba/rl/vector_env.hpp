// N environments stepped in lockstep, with per-environment auto-reset: the rollout source of
// on-policy agents (PPO).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/envs/environment.hpp"

namespace simba {

// VectorEnv<Env> owns N environments of one type meeting the environment concept
// (envs/environment.hpp) and one random engine for their resets, seeded explicitly.
//   reset() resets every environment (in index order, drawing from the engine) and returns the
//   observations, obs_dim x N (column i is environment i).
//   step(actions: act_dim x N, in [-1, 1] or as the environment accepts them) steps every
//   environment once, in index order. For each i the step's reward, terminated and truncated are
//   kept (rewards(), terminated(), truncated(), 1 x N, 0/1). An environment whose episode ended
//   (terminated or truncated) is reset at once, drawing from the engine: observations() then holds
//   the first observation of its next episode, and final_observations() column i the last
//   observation of the episode that ended (what a truncated episode bootstraps from). For an
//   environment that did not end, final_observations() column i equals observations() column i.
//   When both flags are set, terminated wins for bootstrapping (the caller's choice; gae.hpp).
// Episode bookkeeping: the return and length of every finished episode are appended to
// finished_returns() / finished_lengths() (capacity reserved, cleared by clear_finished()).
// step() allocates nothing in steady state (while fewer than the reserved number of finished
// episodes are pending). Throws std::invalid_argument for a wrong action shape (before any
// environment steps) and std::logic_error for step() before reset().
template <typename Env>
class VectorEnv {
  static_assert(envs::check_environment<Env>(),
                "VectorEnv needs a type of the environment concept (rl/envs/environment.hpp)");

 public:
  static constexpr std::size_t kReservedEpisodes = 4096;

  VectorEnv(std::vector<Env> envs, std::uint64_t seed) : envs_(std::move(envs)), rng_(seed) {
    require(!envs_.empty(), "VectorEnv", "needs at least one environment");
    obs_dim_ = static_cast<Index>(envs_[0].observation_dim());
    act_dim_ = static_cast<Index>(envs_[0].action_dim());
    for (std::size_t i = 1; i < envs_.size(); ++i)
      require(static_cast<Index>(envs_[i].observation_dim()) == obs_dim_ &&
                  static_cast<Index>(envs_[i].action_dim()) == act_dim_,
              "VectorEnv",
              "environment " + std::to_string(i) +
                  " has other observation/action dimensions than environment 0");
    const Index n = num_envs();
    obs_.setZero(obs_dim_, n);
    final_obs_.setZero(obs_dim_, n);
    rewards_.setZero(1, n);
    terminated_.setZero(1, n);
    truncated_.setZero(1, n);
    action_.resize(act_dim_);
    scratch_.resize(obs_dim_);
    episode_return_.assign(envs_.size(), 0.0);
    episode_length_.assign(envs_.size(), 0);
    finished_returns_.reserve(kReservedEpisodes);
    finished_lengths_.reserve(kReservedEpisodes);
  }

  Index num_envs() const { return static_cast<Index>(envs_.size()); }
  Index observation_dim() const { return obs_dim_; }
  Index action_dim() const { return act_dim_; }
  Env& env(Index i) { return envs_.at(static_cast<std::size_t>(i)); }
  const Env& env(Index i) const { return envs_.at(static_cast<std::size_t>(i)); }
  Rng& rng() { return rng_; }
  const Rng& rng() const { return rng_; }
  bool started() const { return started_; }

  const Eigen::MatrixXd& reset() {
    for (std::size_t i = 0; i < envs_.size(); ++i) {
      envs_[i].reset(rng_, scratch_);
      store_observation(obs_, static_cast<Index>(i), "reset()");
      episode_return_[i] = 0;
      episode_length_[i] = 0;
    }
    final_obs_ = obs_;
    started_ = true;
    return obs_;
  }

  void step(const Eigen::Ref<const Eigen::MatrixXd>& actions) {
    require_shape("VectorEnv::step", "actions", actions, act_dim_, num_envs());
    if (!started_) throw std::logic_error("VectorEnv::step: called before reset()");
    for (std::size_t k = 0; k < envs_.size(); ++k) {
      const auto i = static_cast<Index>(k);
      action_ = actions.col(i);
      const envs::StepResult r = envs_[k].step(action_, scratch_);
      store_observation(final_obs_, i, "step()");
      rewards_(0, i) = r.reward;
      terminated_(0, i) = r.terminated ? 1.0 : 0.0;
      truncated_(0, i) = r.truncated ? 1.0 : 0.0;
      episode_return_[k] += r.reward;
      ++episode_length_[k];
      if (r.terminated || r.truncated) {
        finished_returns_.push_back(episode_return_[k]);
        finished_lengths_.push_back(episode_length_[k]);
        episode_return_[k] = 0;
        episode_length_[k] = 0;
        envs_[k].reset(rng_, scratch_);
        store_observation(obs_, i, "reset()");
      } else {
        obs_.col(i) = final_obs_.col(i);
      }
    }
  }

  const Eigen::MatrixXd& observations() const { return obs_; }
  const Eigen::MatrixXd& final_observations() const { return final_obs_; }
  const Eigen::MatrixXd& rewards() const { return rewards_; }
  const Eigen::MatrixXd& terminated() const { return terminated_; }
  const Eigen::MatrixXd& truncated() const { return truncated_; }
  const std::vector<double>& finished_returns() const { return finished_returns_; }
  const std::vector<int>& finished_lengths() const { return finished_lengths_; }
  void clear_finished() {
    finished_returns_.clear();
    finished_lengths_.clear();
  }

 private:
  // Copies the observation an environment just wrote into scratch_ to column i of `to`, after
  // checking its size (std::length_error naming the call otherwise: the columns have obs_dim rows).
  void store_observation(Eigen::MatrixXd& to, Index i, const char* call) {
    if (scratch_.size() != obs_dim_)
      throw std::length_error("VectorEnv: environment " + std::to_string(i) + "'s " + call +
                              " wrote an observation of " + std::to_string(scratch_.size()) +
                              " values, expected " + std::to_string(obs_dim_));
    to.col(i) = scratch_;
  }

  std::vector<Env> envs_;
  Rng rng_;
  Index obs_dim_ = 0, act_dim_ = 0;
  bool started_ = false;
  Eigen::MatrixXd obs_, final_obs_, rewards_, terminated_, truncated_;
  Eigen::VectorXd action_;
  Eigen::VectorXd scratch_;  // what each environment's reset() or step() writes, obs_dim
  std::vector<double> episode_return_;
  std::vector<int> episode_length_;
  std::vector<double> finished_returns_;
  std::vector<int> finished_lengths_;
};

}  // namespace simba
