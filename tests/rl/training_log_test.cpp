// Tests of the report windows (include/simba/rl/training_log.hpp) on their own: the means of the
// updates' statistics for each shape of statistics, an empty window, and the rates.
#include "simba/rl/training_log.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

namespace simba {
namespace training_log_test {
namespace {

struct SacLike {  // every optional column
  double critic_loss, actor_loss, alpha, entropy, q_mean;
};
struct Td3Like {  // delayed policy updates, no temperature
  double critic_loss, actor_loss, q_mean;
  bool actor_updated;
};
struct Bare {  // the two required columns only
  double critic_loss, actor_loss;
};

TEST(TrainingLog, EveryColumnIsTheMeanOverTheWindowsUpdates) {
  TrainerWindowSums w;
  w.add(SacLike{1, -2, 0.5, 3, 10});
  w.add(SacLike{2, -4, 0.25, 5, 20});
  w.add(SacLike{6, -9, 0.75, 1, 30});
  EXPECT_EQ(w.count, 3);
  EXPECT_EQ(w.actor_count, 0);  // counted only for statistics with actor_updated
  TrainingReport r;
  w.means_into<SacLike>(r, /*alpha_without_updates=*/99);
  EXPECT_EQ(r.critic_loss, 9.0 / 3);
  EXPECT_EQ(r.actor_loss, -15.0 / 3);
  EXPECT_EQ(r.alpha, 1.5 / 3);
  EXPECT_EQ(r.entropy, 9.0 / 3);
  EXPECT_EQ(r.q_mean, 60.0 / 3);
}

TEST(TrainingLog, WithActorUpdatedTheActorLossIsAMeanOverPolicyUpdatesOnly) {
  static_assert(stats_have_actor_updated_v<Td3Like> && !stats_have_actor_updated_v<SacLike>);
  TrainerWindowSums w;
  w.add(Td3Like{1, 100, 4, false});  // its actor loss is not a policy update's: left out
  w.add(Td3Like{3, -6, 8, true});
  w.add(Td3Like{5, 100, 0, false});
  w.add(Td3Like{7, -2, 0, true});
  EXPECT_EQ(w.count, 4);
  EXPECT_EQ(w.actor_count, 2);
  TrainingReport r;
  w.means_into<Td3Like>(r, 0.1);
  EXPECT_EQ(r.critic_loss, 16.0 / 4);
  EXPECT_EQ(r.actor_loss, -8.0 / 2);
  EXPECT_EQ(r.q_mean, 12.0 / 4);
  EXPECT_TRUE(std::isnan(r.alpha));  // the statistics have none; updates ran, so no fallback
  EXPECT_TRUE(std::isnan(r.entropy));

  // Updates without a policy update: the actor loss has no mean.
  TrainerWindowSums critic_only;
  critic_only.add(Td3Like{1, 5, 0, false});
  critic_only.means_into<Td3Like>(r, 0.1);
  EXPECT_EQ(r.critic_loss, 1.0);
  EXPECT_TRUE(std::isnan(r.actor_loss));
}

TEST(TrainingLog, AnEmptyWindowReportsNaNLossesAndTheGivenTemperature) {
  const TrainerWindowSums empty;
  TrainingReport r;
  empty.means_into<SacLike>(r, 0.01);
  EXPECT_TRUE(std::isnan(r.critic_loss));
  EXPECT_TRUE(std::isnan(r.actor_loss));
  EXPECT_TRUE(std::isnan(r.entropy));
  EXPECT_TRUE(std::isnan(r.q_mean));
  EXPECT_EQ(r.alpha, 0.01);  // e.g. the agent's current temperature during warm-up
  empty.means_into<Bare>(r, std::nan(""));
  EXPECT_TRUE(std::isnan(r.alpha));
}

TEST(TrainingLog, ColumnsTheStatisticsLackAreNaNEvenAfterUpdates) {
  TrainerWindowSums w;
  w.add(Bare{2, 4});
  w.add(Bare{4, 8});
  EXPECT_EQ(w.alpha, 0.0);
  EXPECT_EQ(w.entropy, 0.0);
  EXPECT_EQ(w.q_mean, 0.0);
  TrainingReport r;
  w.means_into<Bare>(r, 0.5);
  EXPECT_EQ(r.critic_loss, 3.0);
  EXPECT_EQ(r.actor_loss, 6.0);
  EXPECT_TRUE(std::isnan(r.alpha));
  EXPECT_TRUE(std::isnan(r.entropy));
  EXPECT_TRUE(std::isnan(r.q_mean));
}

TEST(TrainingLog, RatesAreCountsSinceTheWindowsStartOverItsDuration) {
  using Clock = RateWindow::Clock;
  const Clock::time_point t0 = Clock::now();
  RateWindow rates;
  rates.restart(/*env_steps=*/100, /*updates=*/50, t0);
  TrainingReport r;
  r.env_step = 300;
  r.updates = 150;
  rates.rates_into(r, t0 + std::chrono::seconds(4));
  EXPECT_EQ(r.env_steps_per_s, 50.0);
  EXPECT_EQ(r.updates_per_s, 25.0);
  rates.rates_into(r, t0);  // no time has passed: 0, not a division by zero
  EXPECT_EQ(r.env_steps_per_s, 0.0);
  EXPECT_EQ(r.updates_per_s, 0.0);
  rates.restart(300, 150, t0 + std::chrono::seconds(4));  // a new window starts from the report
  rates.rates_into(r, t0 + std::chrono::seconds(5));
  EXPECT_EQ(r.env_steps_per_s, 0.0);
}

}  // namespace
}  // namespace training_log_test
}  // namespace simba
