// The environment concept shared by the toy tasks, and the small pieces every task uses: the step
// result, the episode clock and the action checks.
//
// An environment is any type E with
//   Index observation_dim() const;
//   Index action_dim() const;
//   int max_episode_steps() const;   // the time limit T of an episode, > 0
//   bool can_terminate() const;      // whether a step can ever return terminated == true
//   const Eigen::VectorXd& reset(Rng& rng);  // starts an episode; returns the first observation
//   StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action);
// (is_environment_v<E> below checks these). The action lies in the agent's space
// [-1, 1]^action_dim and the environment maps it to its own bounds. Observations are double
// vectors of observation_dim owned by the environment: the reference returned by reset() and
// StepResult::observation is overwritten by the next reset() or step(), so an agent that needs
// the previous observation keeps its own copy. A step allocates nothing.
//
// Episodes: the environment counts the steps of the current episode. `terminated` means the task
// reached an absorbing state (no bootstrapping past it); `truncated` means the time limit of
// max_episode_steps() was reached (SAC keeps bootstrapping). Both may be true on the same step, as
// with Gymnasium's TimeLimit. After either, the episode has ended and step() throws
// std::logic_error until the next reset(); step() before the first reset() throws too.
//
// The two task facts configure the agent when it is built from the environment (Sac(env, config),
// resolve() in sac_config.hpp): an unset discount becomes discount_heuristic(max_episode_steps())
// and an unset critic count becomes 2 (clipped double Q) exactly when can_terminate(), as in the
// SimBa paper. Both must be constant for the lifetime of the object.
//
// A copyable environment (copy-constructible and copy-assignable) lets Trainer::step undo a
// refused transition by restoring a copy taken before the step (Trainer::kEnvRollback); a copy
// must be a full, independent value of the task's state (including its own random engines).
// A wrong action size throws std::invalid_argument; a NaN or infinite action throws
// std::domain_error.
//
// Each task also offers step_raw(native_action), the same transition with the action in the task's
// own units (not rescaled from [-1, 1]), and state() / set_state(...) so tests and tools can start
// from a recorded state.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba::envs {

// What one step returns. `observation` refers to the environment's own buffer (see above); the
// reference member makes the struct non-assignable, so bind each result to a new variable. Built
// from a temporary (a vector or an Eigen expression made in the return statement), the reference
// would dangle as soon as step() returned: that does not compile. A named local vector would
// dangle too, and no compiler can tell; keep the observation in a member.
struct StepResult {
  StepResult(const Eigen::VectorXd& observation_, double reward_, bool terminated_, bool truncated_)
      : observation(observation_),
        reward(reward_),
        terminated(terminated_),
        truncated(truncated_) {}
  StepResult(Eigen::VectorXd&&, double, bool, bool) = delete;

  const Eigen::VectorXd& observation;
  double reward;
  bool terminated;
  bool truncated;
};

// Step counter of one episode with a time limit. start() begins an episode (optionally as if
// `elapsed` steps had already been taken, to resume from a recorded state); advance() counts a
// step and reports whether the time limit is reached; an episode ends when a step terminates or
// truncates.
class EpisodeClock {
 public:
  // `owner` names the environment in error messages; it must outlive the clock (a literal).
  EpisodeClock(const char* owner, int max_steps) : owner_(owner), max_steps_(max_steps) {
    if (max_steps <= 0)
      throw std::invalid_argument(std::string(owner) +
                                  ": max_episode_steps must be positive, got " +
                                  std::to_string(max_steps));
  }

  int max_steps() const { return max_steps_; }
  int elapsed() const { return elapsed_; }
  // True between start() and the step that terminates or truncates.
  bool running() const { return running_; }

  void start(int elapsed = 0) {
    if (elapsed < 0 || elapsed >= max_steps_)
      throw std::invalid_argument(std::string(owner_) + ": elapsed steps must lie in [0, " +
                                  std::to_string(max_steps_) + "), got " + std::to_string(elapsed));
    elapsed_ = elapsed;
    running_ = true;
  }

  // Throws std::logic_error unless an episode is running.
  void require_running() const {
    if (running_) return;
    throw std::logic_error(std::string(owner_) + ": step() called " +
                           (elapsed_ == 0 ? std::string("before reset()")
                                          : std::string("after the episode ended; call reset()")));
  }

  // Counts one step; returns true when the time limit is reached (truncation). Ends the episode on
  // termination or truncation.
  bool advance(bool terminated) {
    ++elapsed_;
    const bool truncated = elapsed_ >= max_steps_;
    if (terminated || truncated) running_ = false;
    return truncated;
  }

 private:
  const char* owner_;
  int max_steps_;
  int elapsed_ = 0;
  bool running_ = false;
};

// Throws std::invalid_argument unless `action` has `dim` entries and std::domain_error if one of
// them is NaN or infinite. Builds no string unless it throws (it runs on every step).
inline void check_action(const char* owner, const Eigen::Ref<const Eigen::VectorXd>& action,
                         Index dim) {
  if (action.rows() != dim || action.cols() != 1)
    require_shape(owner, "action", action.rows(), action.cols(), dim, 1);
  for (Index i = 0; i < dim; ++i) {
    if (!std::isfinite(action[i]))
      throw std::domain_error(std::string(owner) + ": action[" + std::to_string(i) +
                              "] is not finite: " + std::to_string(action[i]));
  }
}

// Same for a scalar action.
inline void check_action(const char* owner, double action) {
  if (!std::isfinite(action))
    throw std::domain_error(std::string(owner) +
                            ": action is not finite: " + std::to_string(action));
}

inline double clip(double x, double low, double high) {
  return x < low ? low : (x > high ? high : x);
}

// is_environment_v<E>: E has the members of the concept above with the right return types.
template <typename E, typename = void>
struct is_environment : std::false_type {};

template <typename E>
struct is_environment<
    E, std::void_t<decltype(std::declval<const E&>().observation_dim()),
                   decltype(std::declval<const E&>().action_dim()),
                   decltype(std::declval<const E&>().max_episode_steps()),
                   decltype(std::declval<const E&>().can_terminate()),
                   decltype(std::declval<E&>().reset(std::declval<Rng&>())),
                   decltype(std::declval<E&>().step(std::declval<const Eigen::VectorXd&>()))>>
    : std::bool_constant<
          std::is_convertible_v<decltype(std::declval<const E&>().observation_dim()), Index> &&
          std::is_convertible_v<decltype(std::declval<const E&>().action_dim()), Index> &&
          std::is_convertible_v<decltype(std::declval<const E&>().max_episode_steps()), int> &&
          std::is_same_v<decltype(std::declval<const E&>().can_terminate()), bool> &&
          std::is_same_v<decltype(std::declval<E&>().reset(std::declval<Rng&>())),
                         const Eigen::VectorXd&> &&
          std::is_same_v<decltype(std::declval<E&>().step(std::declval<const Eigen::VectorXd&>())),
                         StepResult>> {};

template <typename E>
inline constexpr bool is_environment_v = is_environment<E>::value;

// One trait per member of the concept, so that a type that misses one is told which
// (check_environment below).
namespace detail {
#define SIMBA_ENV_MEMBER_TRAIT(name, expr, test) \
  template <typename E, typename = void>         \
  struct name : std::false_type {};              \
  template <typename E>                          \
  struct name<E, std::void_t<decltype(expr)>> : std::bool_constant<test<decltype(expr)>> {};
template <typename T>
inline constexpr bool kIndexLike = std::is_convertible_v<T, Index>;
template <typename T>
inline constexpr bool kIntLike = std::is_convertible_v<T, int>;
template <typename T>
inline constexpr bool kBool = std::is_same_v<T, bool>;
template <typename T>
inline constexpr bool kObservationRef = std::is_same_v<T, const Eigen::VectorXd&>;
template <typename T>
inline constexpr bool kStepResult = std::is_same_v<T, StepResult>;
SIMBA_ENV_MEMBER_TRAIT(env_has_observation_dim, std::declval<const E&>().observation_dim(),
                       kIndexLike)
SIMBA_ENV_MEMBER_TRAIT(env_has_action_dim, std::declval<const E&>().action_dim(), kIndexLike)
SIMBA_ENV_MEMBER_TRAIT(env_has_max_episode_steps, std::declval<const E&>().max_episode_steps(),
                       kIntLike)
SIMBA_ENV_MEMBER_TRAIT(env_has_can_terminate, std::declval<const E&>().can_terminate(), kBool)
SIMBA_ENV_MEMBER_TRAIT(env_has_reset, std::declval<E&>().reset(std::declval<Rng&>()),
                       kObservationRef)
SIMBA_ENV_MEMBER_TRAIT(env_has_step,
                       std::declval<E&>().step(std::declval<const Eigen::VectorXd&>()), kStepResult)
#undef SIMBA_ENV_MEMBER_TRAIT
}  // namespace detail

// True for a type of the environment concept; otherwise a compile error for each member that is
// missing or has another type, naming it: `static_assert(envs::check_environment<E>())` where a
// type must be an environment (Trainer, VectorEnv).
template <typename E>
constexpr bool check_environment() {
  static_assert(detail::env_has_observation_dim<E>::value,
                "environment: needs `Index observation_dim() const`");
  static_assert(detail::env_has_action_dim<E>::value,
                "environment: needs `Index action_dim() const`");
  static_assert(detail::env_has_max_episode_steps<E>::value,
                "environment: needs `int max_episode_steps() const` (the time limit, > 0)");
  static_assert(detail::env_has_can_terminate<E>::value,
                "environment: needs `bool can_terminate() const`");
  static_assert(detail::env_has_reset<E>::value,
                "environment: needs `const Eigen::VectorXd& reset(Rng&)` returning a reference to "
                "an observation the environment owns (not a vector by value)");
  static_assert(detail::env_has_step<E>::value,
                "environment: needs `StepResult step(const Eigen::Ref<const Eigen::VectorXd>&)`");
  return is_environment_v<E>;
}

}  // namespace simba::envs
