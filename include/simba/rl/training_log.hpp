// What an off-policy training loop reports: a row per evaluation (TrainingReport) with the means of
// the updates' statistics over the window since the previous row (TrainerWindowSums) and the
// throughput over the same window (RateWindow), and a row per finished episode (EpisodeReport).
// Trainer keeps these; a loop of your own can keep the same ones.
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

namespace simba {

// What the loop reports after each evaluation (one row of a learning curve). The loss columns are
// means over the updates since the previous report (NaN when there were none, e.g. in warm-up, or
// when the agent's statistics lack the field: alpha and entropy for Td3; the actor loss is a mean
// over the window's policy updates for an agent whose statistics have actor_updated); the rates
// are over the same window.
struct TrainingReport {
  std::int64_t env_step = 0;
  std::int64_t updates = 0;  // total
  double wall_seconds = 0;   // total training time, across resumes
  double eval_return_mean = 0;
  double eval_return_std = 0;
  double critic_loss = 0, actor_loss = 0, alpha = 0, entropy = 0, q_mean = 0;
  double env_steps_per_s = 0;
  double updates_per_s = 0;
};

// One finished training episode.
struct EpisodeReport {
  std::int64_t env_step = 0;  // total env steps when it ended
  std::int64_t episode = 0;   // 1 for the first
  double episode_return = 0;
  int length = 0;
  bool terminated = false;  // else truncated by the time limit
};

namespace detail {
template <typename T, typename = void>
struct has_alpha_stat : std::false_type {};
template <typename T>
struct has_alpha_stat<T, std::void_t<decltype(std::declval<const T&>().alpha)>> : std::true_type {};
template <typename T, typename = void>
struct has_entropy_stat : std::false_type {};
template <typename T>
struct has_entropy_stat<T, std::void_t<decltype(std::declval<const T&>().entropy)>>
    : std::true_type {};
template <typename T, typename = void>
struct has_q_mean_stat : std::false_type {};
template <typename T>
struct has_q_mean_stat<T, std::void_t<decltype(std::declval<const T&>().q_mean)>> : std::true_type {
};
template <typename T, typename = void>
struct has_actor_updated_stat : std::false_type {};
template <typename T>
struct has_actor_updated_stat<T, std::void_t<decltype(std::declval<const T&>().actor_updated)>>
    : std::true_type {};
}  // namespace detail

// Whether an update's statistics type has a bool actor_updated (TD3's delayed policy updates):
// the window then counts policy updates and averages the actor loss over them alone.
template <typename Stats>
inline constexpr bool stats_have_actor_updated_v = detail::has_actor_updated_stat<Stats>::value;

// Sums over the updates of the current logging window (saved with checkpoints, so that a resumed
// run reports the same means). Stats is an update's statistics: critic_loss and actor_loss
// (double), optionally alpha, entropy, q_mean and actor_updated (trainer_agent.hpp).
struct TrainerWindowSums {
  std::int64_t count = 0;
  double critic_loss = 0, actor_loss = 0, alpha = 0, entropy = 0, q_mean = 0;
  // Updates that were policy updates, for agents whose statistics have actor_updated (saved only
  // for them, so Sac trainer checkpoints keep their layout).
  std::int64_t actor_count = 0;

  // Adds one update: critic_loss always; actor_loss always, or only when actor_updated (counted in
  // actor_count) where Stats has it; alpha, entropy and q_mean where Stats has them.
  template <typename Stats>
  void add(const Stats& s) {
    ++count;
    critic_loss += s.critic_loss;
    if constexpr (stats_have_actor_updated_v<Stats>) {
      if (s.actor_updated) {
        actor_loss += s.actor_loss;
        ++actor_count;
      }
    } else {
      actor_loss += s.actor_loss;
    }
    if constexpr (detail::has_alpha_stat<Stats>::value) alpha += s.alpha;
    if constexpr (detail::has_entropy_stat<Stats>::value) entropy += s.entropy;
    if constexpr (detail::has_q_mean_stat<Stats>::value) q_mean += s.q_mean;
  }

  // Writes the window's means into r's loss columns: each sum over count, the actor loss over
  // actor_count where Stats has actor_updated, NaN for an empty window or a field Stats lacks.
  // A window without updates reports `alpha_without_updates` as its alpha (the agent's current
  // temperature, or NaN for an agent without one).
  template <typename Stats>
  void means_into(TrainingReport& r, double alpha_without_updates) const {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double n = static_cast<double>(count);
    r.critic_loss = count ? critic_loss / n : nan;
    if constexpr (stats_have_actor_updated_v<Stats>)
      r.actor_loss = actor_count ? actor_loss / static_cast<double>(actor_count) : nan;
    else
      r.actor_loss = count ? actor_loss / n : nan;
    if (!count)
      r.alpha = alpha_without_updates;
    else
      r.alpha = detail::has_alpha_stat<Stats>::value ? alpha / n : nan;
    r.entropy = count && detail::has_entropy_stat<Stats>::value ? entropy / n : nan;
    r.q_mean = count && detail::has_q_mean_stat<Stats>::value ? q_mean / n : nan;
  }
};

// The throughput of a report: env steps and updates per second since the window's start (the
// previous report, or the start of this session: a resumed run starts a new window).
class RateWindow {
 public:
  using Clock = std::chrono::steady_clock;

  // Starts a window at `now` with these totals.
  void restart(std::int64_t env_steps, std::int64_t updates, Clock::time_point now = Clock::now()) {
    start_ = now;
    env_steps_ = env_steps;
    updates_ = updates;
  }

  // Sets r.env_steps_per_s and r.updates_per_s from r.env_step and r.updates at `now` (0 when no
  // time has passed since the window's start).
  void rates_into(TrainingReport& r, Clock::time_point now = Clock::now()) const {
    const double s = std::chrono::duration<double>(now - start_).count();
    r.env_steps_per_s = s > 0 ? static_cast<double>(r.env_step - env_steps_) / s : 0;
    r.updates_per_s = s > 0 ? static_cast<double>(r.updates - updates_) / s : 0;
  }

 private:
  Clock::time_point start_ = Clock::now();
  std::int64_t env_steps_ = 0, updates_ = 0;
};

}  // namespace simba
