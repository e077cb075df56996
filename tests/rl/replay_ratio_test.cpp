// Tests of the replay-ratio schedule (include/simba/rl/replay_ratio.hpp) on its own: warm-up
// boundary, whole and fractional ratios against the closed form, resuming mid-way, bounds; and that
// the Trainer runs exactly this schedule.
#include "simba/rl/replay_ratio.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/trainer.hpp"
#include "support/tiny_sac.hpp"

namespace simba {
namespace replay_ratio_test {
namespace {

// The updates each of `steps` env steps is owed, in order.
std::vector<std::int64_t> owed(ReplayRatio& schedule, int steps) {
  std::vector<std::int64_t> out;
  for (int i = 0; i < steps; ++i) out.push_back(schedule.step());
  return out;
}

TEST(ReplayRatio, WarmupStepsAreOwedNothingAndTheStepAfterTheLastIsOwedItsShare) {
  ReplayRatio schedule(2.0, /*warmup_steps=*/3);
  for (int t = 1; t <= 3; ++t) {
    EXPECT_TRUE(schedule.next_is_warmup()) << "step " << t;
    EXPECT_EQ(schedule.step(), 0) << "step " << t;
    EXPECT_EQ(schedule.accumulator(), 0.0);
  }
  EXPECT_FALSE(schedule.next_is_warmup());
  EXPECT_EQ(schedule.step(), 2);  // step 4, the first after warm-up
  EXPECT_EQ(schedule.steps_taken(), 4);
  EXPECT_EQ(schedule.updates_through(3), 0);
  EXPECT_EQ(schedule.updates_through(4), 2);

  // Half an update per step: the first step after warm-up carries its half, the second pays.
  ReplayRatio half(0.5, 5);
  EXPECT_EQ(owed(half, 8), (std::vector<std::int64_t>{0, 0, 0, 0, 0, 0, 1, 0}));
  EXPECT_EQ(half.accumulator(), 0.5);
  EXPECT_EQ(half.updates_through(6), 0);
  EXPECT_EQ(half.updates_through(7), 1);

  // No warm-up: the first step is owed its updates.
  ReplayRatio none(1.0);
  EXPECT_FALSE(none.next_is_warmup());
  EXPECT_EQ(none.step(), 1);
}

// Each step is owed floor(r) or floor(r) + 1, and the running total after every step t is the
// closed form floor(max(0, t - warmup) * r').
TEST(ReplayRatio, FractionalRatiosOweFloorOrCeilAndMatchTheClosedFormAfterEveryStep) {
  for (const double r : {0.3, 1.0 / 3.0, 0.5, 2.7, 0.999, 1e-17, 0.0, 3.0, 1023.999}) {
    const std::int64_t warmup = 7;
    ReplayRatio schedule(r, warmup);
    const auto floor_r = static_cast<std::int64_t>(std::floor(r));
    std::int64_t total = 0;
    for (std::int64_t t = 1; t <= 20'000; ++t) {
      const std::int64_t n = schedule.step();
      if (t <= warmup) {
        ASSERT_EQ(n, 0) << r << " step " << t;
      } else {
        ASSERT_TRUE(n == floor_r || n == floor_r + 1) << r << " step " << t << ": " << n;
      }
      total += n;
      ASSERT_EQ(total, schedule.updates_through(t)) << r << " after " << t << " steps";
    }
    EXPECT_GE(schedule.accumulator(), 0.0);
    EXPECT_LT(schedule.accumulator(), 1.0);
  }
  // 1e-17 is below the 2^-52 grid: rounded to 0, it is never owed an update.
  EXPECT_EQ(ReplayRatio(1e-17).updates_through(1'000'000), 0);
  // 0.3 rounded to the grid is just above 0.3: 3 updates per 10 steps, not one fewer.
  EXPECT_EQ(ReplayRatio(0.3, 10).updates_through(1'000'010), 300'000);
}

// A schedule built again from (steps taken, accumulator) anywhere, in warm-up, at its last step
// or after it, continues exactly as the uninterrupted one.
TEST(ReplayRatio, ResumedMidWayContinuesExactlyAsTheUninterruptedSchedule) {
  for (const double r : {0.3, 2.7, 1.0}) {
    ReplayRatio straight(r, 10);
    const std::vector<std::int64_t> reference = owed(straight, 200);
    for (const int stop : {0, 4, 9, 10, 11, 57, 199}) {
      ReplayRatio first(r, 10);
      std::vector<std::int64_t> seen = owed(first, stop);
      ReplayRatio resumed(r, 10, first.steps_taken(), first.accumulator());
      EXPECT_EQ(resumed.next_is_warmup(), stop < 10);
      const std::vector<std::int64_t> rest = owed(resumed, 200 - stop);
      seen.insert(seen.end(), rest.begin(), rest.end());
      EXPECT_EQ(seen, reference) << "ratio " << r << " resumed after " << stop << " steps";
      EXPECT_EQ(resumed.accumulator(), straight.accumulator());
    }
  }
}

TEST(ReplayRatio, RefusesOutOfRangeSettingsAndAnUnrepresentableTotal) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW((void)ReplayRatio(-0.5), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(nan), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(1024.5), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(1e17), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(1.0, -1), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(1.0, 0, -1), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(1.0, 0, 0, 1.0), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(1.0, 0, 0, -1e-300), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(1.0, 0, 0, nan), std::invalid_argument);
  EXPECT_THROW((void)ReplayRatio(1.0).updates_through(-1), std::invalid_argument);
  try {
    (void)ReplayRatio(1e17);
    ADD_FAILURE() << "ratio 1e17 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "ReplayRatio: the replay ratio must be in [0, 1024], got 1e+17");
  }
  // The largest ratio: exactly 1024 per step, up to the largest total an int64 holds.
  ReplayRatio most(ReplayRatio::kMaxRatio);
  EXPECT_EQ(most.step(), 1024);
  const std::int64_t steps = std::numeric_limits<std::int64_t>::max() / 1024;
  EXPECT_EQ(most.updates_through(steps), steps * 1024);
  EXPECT_THROW((void)most.updates_through(steps + 1), std::overflow_error);
  EXPECT_THROW((void)ReplayRatio(1023.75).updates_through(std::numeric_limits<std::int64_t>::max()),
               std::overflow_error);
  // A fraction alone over 2^63 steps stays representable.
  const std::int64_t max = std::numeric_limits<std::int64_t>::max();
  EXPECT_EQ(ReplayRatio(0.5).updates_through(max), max / 2);
}

// After n steps from 0, exactly floor(n * r') updates, r' = the ratio with its fraction on the
// 2^-52 grid, and the accumulator is exactly the remaining fraction.
TEST(ReplayRatio, TheAccumulatorIsExactOverAMillionSteps) {
  __extension__ using U128 = unsigned __int128;
  for (const double r : {0.3, 0.1, 1.0 / 3.0, 2.7, 1023.999, 0.5, 1e-17}) {
    const double whole = std::floor(r);
    const auto units = static_cast<std::uint64_t>(std::nearbyint(std::ldexp(r - whole, 52)));
    double acc = 0;
    std::int64_t total = 0;
    const std::int64_t n = 1'000'000;
    for (std::int64_t i = 0; i < n; ++i) total += replay_updates_for_step(r, acc);
    const U128 scaled = static_cast<U128>(n) * units;
    const auto expected = static_cast<std::int64_t>(n * static_cast<std::int64_t>(whole) +
                                                    static_cast<std::int64_t>(scaled >> 52));
    EXPECT_EQ(total, expected) << r;
    EXPECT_EQ(ReplayRatio(r).updates_through(n), expected) << r;
    const auto rest = static_cast<std::uint64_t>(scaled & ((U128{1} << 52) - 1));
    EXPECT_EQ(acc, std::ldexp(static_cast<double>(rest), -52)) << r;
  }
  double acc = 0.75;
  EXPECT_EQ(replay_updates_for_step(ReplayRatio::kMaxRatio, acc), 1024);
  EXPECT_EQ(acc, 0.75);
  EXPECT_THROW(replay_updates_for_step(1e17, acc), std::invalid_argument);
  EXPECT_THROW(replay_updates_for_step(std::nan(""), acc), std::invalid_argument);
}

// The trainer runs this schedule: after every step its update count is the closed form and its
// replay_schedule() is where a schedule of its own would stand.
TEST(ReplayRatio, TheTrainerRunsExactlyThisSchedule) {
  SacConfig c = simba_test::tiny_sac_config();
  c.warmup_steps = 12;
  c.replay_ratio = 0.7;
  Sac<float> agent(3, 1, c);
  Trainer<envs::Pendulum> t(agent, envs::Pendulum(), envs::Pendulum(), simba_test::quiet_loop());
  ReplayRatio own(0.7, 12);
  for (int i = 0; i < 60; ++i) {
    EXPECT_EQ(t.replay_schedule().next_is_warmup(), own.next_is_warmup()) << i;
    t.step();
    (void)own.step();
    ASSERT_EQ(t.updates(), own.updates_through(t.env_steps())) << "after " << t.env_steps();
    ASSERT_EQ(t.replay_accumulator(), own.accumulator());
    ASSERT_EQ(t.replay_schedule().steps_taken(), own.steps_taken());
  }
}

}  // namespace
}  // namespace replay_ratio_test
}  // namespace simba
