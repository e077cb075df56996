#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/v2/reward_scaler.hpp"

namespace simba {
namespace v2_reward_scaler_test {
namespace {

TEST(RewardScaler, StartsAtThePrior) {
  const RewardScaler s(0.99);
  EXPECT_EQ(s.statistics().G, 0.0);
  EXPECT_EQ(s.statistics().G_max, 0.0);
  EXPECT_EQ(s.statistics().mean, 0.0);
  EXPECT_EQ(s.statistics().var, 1.0);
  EXPECT_EQ(s.statistics().count, 1e-4);
  EXPECT_EQ(s.denominator(), std::sqrt(1.0 + 1e-8));
  EXPECT_EQ(s.scale(2.0), 2.0 / std::sqrt(1.0 + 1e-8));
}

// gamma 0.5, rewards 1, 2, 3 (done), -4. By hand (the values were worked through the update rule
// of the header's comment with a calculator, to 16 digits):
//   step 1: G = 1;              mean = 1 / 1.0001, var = (1e-4 + 1e-4 / 1.0001) / 1.0001,
//           G_max = 1: sqrt(var + 1e-8) = 0.01414 < G_max / 5 = 0.2, so rewards scale by 1 / 0.2.
//   step 2: G = 0.5 * 1 + 2 = 2.5
//   step 3: done: G = 3 (the return restarts before the reward is added)
//   step 4: G = 0.5 * 3 - 4 = -2.5, |G| < G_max = 3; now sqrt(var + 1e-8) wins.
TEST(RewardScaler, MatchesHandComputedStatistics) {
  RewardScaler s(0.5);
  s.observe(1.0, 0.0);
  EXPECT_EQ(s.statistics().G, 1.0);
  EXPECT_NEAR(s.statistics().mean, 0.9999000099990001, 1e-15);
  EXPECT_NEAR(s.statistics().var, 0.00019997000399950008, 1e-18);
  EXPECT_NEAR(s.statistics().count, 1.0001, 1e-15);
  EXPECT_EQ(s.statistics().G_max, 1.0);
  EXPECT_DOUBLE_EQ(s.denominator(), 0.2);
  EXPECT_DOUBLE_EQ(s.scale(1.0), 5.0);

  s.observe(2.0, 0.0);
  EXPECT_EQ(s.statistics().G, 2.5);
  EXPECT_NEAR(s.statistics().mean, 1.7499125043747812, 1e-14);
  EXPECT_NEAR(s.statistics().var, 0.5626749835949532, 1e-14);
  EXPECT_EQ(s.statistics().G_max, 2.5);
  EXPECT_NEAR(s.denominator(), 0.7501166533246367, 1e-14);  // sqrt(0.56267 + 1e-8) > 2.5 / 5

  s.observe(3.0, 1.0);
  EXPECT_EQ(s.statistics().G, 3.0);
  EXPECT_NEAR(s.statistics().mean, 2.1665944468517715, 1e-14);
  EXPECT_NEAR(s.statistics().var, 0.7223879522227543, 1e-14);
  EXPECT_EQ(s.statistics().G_max, 3.0);
  EXPECT_NEAR(s.denominator(), 0.8499340928700027, 1e-14);

  s.observe(-4.0, 0.0);
  EXPECT_EQ(s.statistics().G, -2.5);
  EXPECT_NEAR(s.statistics().mean, 0.9999750006249841, 1e-14);
  EXPECT_NEAR(s.statistics().var, 4.624934376015616, 1e-13);
  EXPECT_NEAR(s.statistics().count, 4.0001, 1e-14);
  EXPECT_EQ(s.statistics().G_max, 3.0);
  EXPECT_NEAR(s.denominator(), 2.150566061765045, 1e-14);
  EXPECT_NEAR(s.scale(-1.0), -0.46499385337610366, 1e-14);
}

TEST(RewardScaler, GMaxBoundWinsForARareLargeReturn) {
  // Many zero rewards keep var tiny; one reward of 100 sets G_max = 100: denominator 100 / 5.
  RewardScaler s(0.0);
  for (int i = 0; i < 1000; ++i) s.observe(0.0, 0.0);
  s.observe(100.0, 0.0);
  EXPECT_EQ(s.statistics().G_max, 100.0);
  EXPECT_LT(std::sqrt(s.statistics().var + 1e-8), 20.0);
  EXPECT_EQ(s.denominator(), 20.0);
  EXPECT_EQ(s.scale(10.0), 0.5);
}

TEST(RewardScaler, CheckpointRoundTripIsExact) {
  RewardScaler a(0.99);
  for (int i = 0; i < 37; ++i) a.observe(std::sin(0.3 * i), i % 10 == 9 ? 1.0 : 0.0);
  std::stringstream io;
  a.save(io);
  RewardScaler b(0.99);
  b.load(io);
  EXPECT_EQ(b.statistics().G, a.statistics().G);
  EXPECT_EQ(b.statistics().G_max, a.statistics().G_max);
  EXPECT_EQ(b.statistics().mean, a.statistics().mean);
  EXPECT_EQ(b.statistics().var, a.statistics().var);
  EXPECT_EQ(b.statistics().count, a.statistics().count);
  a.observe(0.7, 0.0);
  b.observe(0.7, 0.0);
  EXPECT_EQ(a.scale(1.3), b.scale(1.3));

  // Another discount is refused, and the scaler keeps its statistics.
  std::stringstream again;
  a.save(again);
  RewardScaler c(0.9);
  EXPECT_THROW(c.load(again), CheckpointError);
  EXPECT_EQ(c.statistics().count, 1e-4);
  // A damaged image too.
  std::string bytes;
  {
    std::stringstream s;
    a.save(s);
    bytes = s.str();
  }
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x5a);
  std::stringstream damaged(bytes);
  RewardScaler d(0.99);
  EXPECT_THROW(d.load(damaged), CheckpointError);
  EXPECT_EQ(d.statistics().count, 1e-4);
}

TEST(RewardScaler, RejectsBadInputAndKeepsItsStatistics) {
  RewardScaler s(0.9);
  s.observe(1.0, 0.0);
  const RewardScalerStatistics before = s.statistics();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf, -inf}) {
    try {
      s.observe(bad, 0.0);
      ADD_FAILURE() << "no throw for " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("reward is not finite"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(s.observe(1.0, 2.0), std::invalid_argument);
  EXPECT_THROW(s.observe(1.0, nan), std::invalid_argument);
  EXPECT_THROW(s.observe(1e308, 0.0), std::invalid_argument);  // G^2 overflows the variance
  EXPECT_EQ(s.statistics().G, before.G);
  EXPECT_EQ(s.statistics().count, before.count);
  EXPECT_EQ(s.statistics().var, before.var);
  EXPECT_THROW(RewardScaler(1.5), std::invalid_argument);
  EXPECT_THROW(RewardScaler(0.9, 0.0), std::invalid_argument);
  RewardScalerStatistics negative;
  negative.var = -1;
  EXPECT_THROW(s.set_statistics(negative), std::invalid_argument);
}

// Issue 23 item 8: a training loop folds the step's reward in after the step's updates (the
// reference's order), so an overflow there escaped a step that had already committed. check()
// tells beforehand, with observe()'s exact exception, and changes nothing; the overflow message
// says what overflowed.
TEST(RewardScaler, CheckRefusesExactlyWhatObserveRefusesAndChangesNothing) {
  RewardScaler s(0.9);
  s.observe(1.0, 0.0);
  const RewardScalerStatistics before = s.statistics();
  const auto message = [](const auto& call) {
    try {
      call();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no exception)");
  };
  for (const auto& [reward, done] : std::vector<std::pair<double, double>>{
           {std::numeric_limits<double>::quiet_NaN(), 0.0}, {1.0, 2.0}, {1e200, 0.0}}) {
    const std::string checked = message([&] { s.check(reward, done); });
    EXPECT_EQ(checked, message([&] { s.observe(reward, done); }));
    EXPECT_NE(checked, "(no exception)");
    EXPECT_EQ(s.statistics().G, before.G);
    EXPECT_EQ(s.statistics().var, before.var);
    EXPECT_EQ(s.statistics().count, before.count);
  }
  EXPECT_EQ(message([&] { s.observe(1e200, 0.0); }),
            "RewardScaler::observe: the return's statistics would overflow (reward 1e+200, "
            "discounted return 1 -> 1e+200, variance " +
                number_string(before.var) + " -> inf); statistics unchanged");
  s.check(2.0, 1.0);  // a reward that fits: no exception, no change
  EXPECT_EQ(s.statistics().count, before.count);
  s.observe(2.0, 1.0);
  EXPECT_EQ(s.statistics().G, 2.0);
}

}  // namespace
}  // namespace v2_reward_scaler_test
}  // namespace simba
