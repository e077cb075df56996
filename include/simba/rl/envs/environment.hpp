// The environment concept shared by the toy tasks, and the small pieces every task uses: the step
// result, the episode clock and the action and observation checks.
//
// An environment is any type E with
//   Index observation_dim() const;
//   Index action_dim() const;
//   int max_episode_steps() const;   // the time limit T of an episode, > 0
//   bool can_terminate() const;      // whether a step can ever return terminated == true
//   void reset(Rng& rng, Eigen::VectorXd& observation);  // starts an episode
//   StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action,
//                   Eigen::VectorXd& observation);
// (check_environment<E>() below names a missing or mistyped member). The action lies in the
// agent's space [-1, 1]^action_dim and the environment maps it to its own bounds.
//
// Observations are written into a vector the caller owns: reset() writes the first observation of
// an episode and step() the observation after the step into `observation`, which must then hold
// observation_dim() doubles (assigning resizes it; the caller checks the size and the values).
// Nothing the environment returns refers to its own memory, so an observation built in a local
// vector and assigned to `observation` is safe, and since the caller passes the same vector on
// every step, of the right size, no allocation happens in the steady state.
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
// Rollback is an explicit option of the trainer (TrainerConfig::rollback_environment): with it, a
// copyable environment (copy-constructible and copy-assignable) lets Trainer::step undo a refused
// transition by restoring a copy taken before the step; a copy must then be a full, independent
// value of the task's state (including its own random engines).
// A wrong action size throws std::invalid_argument; a NaN or infinite action throws
// std::domain_error.
//
// Each task of the library also offers, for tests and tools: observation(), its current
// observation; reset(rng) and step(action) with one argument, which return that buffer and the
// step's result; step_raw(native_action), the same transition with the action in the task's own
// units (not rescaled from [-1, 1]); and state() / set_state(...) to start from a recorded state.
// They are not part of the concept.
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

// What one step returns besides the observation (which step() writes into the caller's vector).
struct StepResult {
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
};

// The concept's reset() and step() for a task that keeps its current observation in a buffer of its
// own (the library's tasks): Derived has kName, observation_dim(), observation(), and reset(rng) /
// step(action) with one argument, which update that buffer; these copy it into the caller's vector.
// Derived brings both forms into scope with `using CopiesObservation<Derived>::reset;` and
// `...::step;`.
template <class Derived>
class CopiesObservation {
 public:
  void reset(Rng& rng, Eigen::VectorXd& observation) {
    observation = static_cast<Derived&>(*this).reset(rng);
  }
  StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action, Eigen::VectorXd& observation) {
    Derived& self = static_cast<Derived&>(*this);
    const StepResult r = self.step(action);
    observation = self.observation();
    return r;
  }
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
                   decltype(std::declval<E&>().reset(std::declval<Rng&>(),
                                                     std::declval<Eigen::VectorXd&>())),
                   decltype(std::declval<E&>().step(std::declval<const Eigen::VectorXd&>(),
                                                    std::declval<Eigen::VectorXd&>()))>>
    : std::bool_constant<
          std::is_convertible_v<decltype(std::declval<const E&>().observation_dim()), Index> &&
          std::is_convertible_v<decltype(std::declval<const E&>().action_dim()), Index> &&
          std::is_convertible_v<decltype(std::declval<const E&>().max_episode_steps()), int> &&
          std::is_same_v<decltype(std::declval<const E&>().can_terminate()), bool> &&
          std::is_void_v<decltype(std::declval<E&>().reset(std::declval<Rng&>(),
                                                           std::declval<Eigen::VectorXd&>()))> &&
          std::is_same_v<decltype(std::declval<E&>().step(std::declval<const Eigen::VectorXd&>(),
                                                          std::declval<Eigen::VectorXd&>())),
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
inline constexpr bool kVoid = std::is_void_v<T>;
template <typename T>
inline constexpr bool kStepResult = std::is_same_v<T, StepResult>;
SIMBA_ENV_MEMBER_TRAIT(env_has_observation_dim, std::declval<const E&>().observation_dim(),
                       kIndexLike)
SIMBA_ENV_MEMBER_TRAIT(env_has_action_dim, std::declval<const E&>().action_dim(), kIndexLike)
SIMBA_ENV_MEMBER_TRAIT(env_has_max_episode_steps, std::declval<const E&>().max_episode_steps(),
                       kIntLike)
SIMBA_ENV_MEMBER_TRAIT(env_has_can_terminate, std::declval<const E&>().can_terminate(), kBool)
SIMBA_ENV_MEMBER_TRAIT(env_has_reset,
                       std::declval<E&>().reset(std::declval<Rng&>(),
                                                std::declval<Eigen::VectorXd&>()),
                       kVoid)
SIMBA_ENV_MEMBER_TRAIT(env_has_step,
                       std::declval<E&>().step(std::declval<const Eigen::VectorXd&>(),
                                               std::declval<Eigen::VectorXd&>()),
                       kStepResult)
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
                "environment: needs `void reset(Rng&, Eigen::VectorXd& observation)` "
                "writing the first observation into the caller's vector");
  static_assert(detail::env_has_step<E>::value,
                "environment: needs `StepResult step(const Eigen::Ref<const Eigen::VectorXd>& "
                "action, Eigen::VectorXd& observation)` writing the next observation "
                "into the caller's vector");
  return is_environment_v<E>;
}

}  // namespace simba::envs
