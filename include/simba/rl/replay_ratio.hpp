// The replay-ratio schedule of an off-policy loop: which environment steps are warm-up and how many
// agent updates each later step is owed. Trainer runs it; a loop of your own can run the same one.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "simba/core/error.hpp"

namespace simba {

// The schedule as a value: a ratio r (updates per env step) after warmup_steps env steps without
// updates. Env steps are counted from 1: step t is a warm-up step when t <= warmup_steps and is
// owed no update; each later step is owed floor(r') or floor(r') + 1 updates (r' is r with its
// fraction rounded to a multiple of 2^-52, see replay_updates_for_step), so that after T steps from
// a fresh schedule exactly updates_through(T) = floor(max(0, T - warmup_steps) * r') updates are
// owed. Its whole state is the number of steps taken and the accumulator (in [0, 1)); a loop that
// saves both and builds the schedule again from them continues it exactly as if it had not stopped.
// Typical use, once per env step:
//
//   const bool warm = schedule.next_is_warmup();   // act uniformly at random while warm
//   ... step the environment, store the transition ...
//   for (std::int64_t n = schedule.step(); n > 0; --n) agent.update(sample());
//
// Allocates nothing; copyable.
class ReplayRatio {
 public:
  // The largest ratio (SacConfig::kMaxReplayRatio, the bound of every agent's config): one env
  // step runs at most this many updates plus one.
  static constexpr double kMaxRatio = 1024;

  // Throws std::invalid_argument unless ratio is in [0, kMaxRatio], warmup_steps and
  // steps_taken are >= 0 and accumulator is in [0, 1).
  explicit ReplayRatio(double ratio, std::int64_t warmup_steps = 0, std::int64_t steps_taken = 0,
                       double accumulator = 0)
      : ratio_(ratio), warmup_(warmup_steps), steps_(steps_taken), accumulator_(accumulator) {
    // The messages are built only on failure: a loop may build a schedule at every step.
    if (!(std::isfinite(ratio) && ratio >= 0 && ratio <= kMaxRatio))
      throw std::invalid_argument("ReplayRatio: the replay ratio must be in [0, 1024], got " +
                                  number_string(ratio));
    require(warmup_steps >= 0 && steps_taken >= 0, "ReplayRatio",
            "warmup_steps and steps_taken must be >= 0");
    if (!(std::isfinite(accumulator) && accumulator >= 0 && accumulator < 1))
      throw std::invalid_argument("ReplayRatio: the accumulator must be in [0, 1), got " +
                                  number_string(accumulator));
  }

  // Whether the next env step (number steps_taken() + 1) is a warm-up step.
  bool next_is_warmup() const { return steps_ < warmup_; }

  // Records one env step and returns the updates it is owed: 0 for a warm-up step (the accumulator
  // is then unchanged), else floor(r') or floor(r') + 1.
  std::int64_t step();

  // The updates owed after `env_steps` (>= 0) steps from a fresh schedule (accumulator 0):
  // floor(max(0, env_steps - warmup_steps) * r'), computed exactly. Throws std::overflow_error when
  // that is beyond std::int64_t.
  std::int64_t updates_through(std::int64_t env_steps) const {
    require(env_steps >= 0, "ReplayRatio::updates_through", "env_steps must be >= 0");
    if (env_steps <= warmup_) return 0;
    const auto n = static_cast<std::uint64_t>(env_steps - warmup_);
    const double whole = std::floor(ratio_);
    const auto units = static_cast<std::uint64_t>(std::nearbyint(std::ldexp(ratio_ - whole, 52)));
    // floor(n * units / 2^52) from 32-bit limbs: n * units < 2^63 * 2^52.
    const std::uint64_t mask = 0xFFFFFFFFULL;
    const std::uint64_t ll = (n & mask) * (units & mask), lh = (n & mask) * (units >> 32),
                        hl = (n >> 32) * (units & mask), hh = (n >> 32) * (units >> 32);
    const std::uint64_t mid = (ll >> 32) + (lh & mask) + (hl & mask);
    const std::uint64_t high = hh + (lh >> 32) + (hl >> 32) + (mid >> 32);  // bits 64..127
    const std::uint64_t low = (mid << 32) | (ll & mask);                    // bits 0..63
    const std::uint64_t fractional = (high << 12) | (low >> 52);
    constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
    const auto q = static_cast<std::uint64_t>(whole);
    if ((high >> 52) != 0 || fractional > kMax || (q != 0 && n > (kMax - fractional) / q))
      throw std::overflow_error("ReplayRatio::updates_through: more than 2^63 - 1 updates");
    return static_cast<std::int64_t>(n * q + fractional);
  }

  double ratio() const { return ratio_; }
  std::int64_t warmup_steps() const { return warmup_; }
  std::int64_t steps_taken() const { return steps_; }
  // The fraction of an update owed, in [0, 1): with steps_taken(), what a resume needs.
  double accumulator() const { return accumulator_; }

 private:
  double ratio_;
  std::int64_t warmup_;
  std::int64_t steps_;
  double accumulator_;
};

// The replay-ratio accumulator, exact. The ratio r in [0, ReplayRatio::kMaxRatio] is used as its
// whole part q plus its fraction rounded to a multiple of 2^-52 (r' = q + f); the accumulator stays
// a multiple of 2^-52 in [0, 1), so every sum below is exact and the accumulator can never freeze
// (a growing double accumulator stops changing at 2^53). Returns the number of updates of one env
// step, q or q + 1, and advances `accumulator`; after n steps from 0, exactly floor(n * r')
// updates have run. An accumulator off the grid (only from a hand-made checkpoint) is first put
// back on it. Throws std::invalid_argument for a ratio out of range.
inline std::int64_t replay_updates_for_step(double ratio, double& accumulator) {
  require(std::isfinite(ratio) && ratio >= 0 && ratio <= ReplayRatio::kMaxRatio,
          "replay_updates_for_step", "replay ratio out of [0, kMaxReplayRatio]");
  const double whole = std::floor(ratio);
  const double fraction = std::ldexp(std::nearbyint(std::ldexp(ratio - whole, 52)), -52);
  double acc = std::ldexp(std::nearbyint(std::ldexp(accumulator, 52)), -52) + fraction;
  std::int64_t updates = static_cast<std::int64_t>(whole);
  while (acc >= 1.0) {  // at most twice: acc < 2
    acc -= 1.0;
    ++updates;
  }
  accumulator = acc;
  return updates;
}

inline std::int64_t ReplayRatio::step() {
  const bool warm = next_is_warmup();
  ++steps_;
  return warm ? 0 : replay_updates_for_step(ratio_, accumulator_);
}

}  // namespace simba
