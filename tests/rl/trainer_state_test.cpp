// Tests of what keeps a run's state and log consistent across saves (include/simba/rl/trainer.hpp,
// core/loadable_image.hpp, rl/staged_agent_checkpoint.hpp): nothing is saved that its loader would
// refuse, a run whose state is no longer representable stops at the next evaluation, an evaluation
// can be interrupted and is made again on resume, and a final evaluation off the eval_every grid
// (preview_report) does not change the logging windows of a longer run resumed from it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "simba/core/loadable_image.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/trainer.hpp"
#include "support/tiny_sac.hpp"

namespace simba {
namespace trainer_state_test {
namespace {

using envs::Pendulum;
using simba_test::tiny_sac_config;

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Makes the first critic's AdamW second moment overflow to inf in float, as a learning rate far
// too large does after a few thousand steps (g^2 * (1 - beta2) above 3.4e38).
void overflow_second_moment(Sac<float>& agent) {
  agent.critic(0).params().grads().setConstant(1e30f);
  agent.critic_optimizer(0).step();
  agent.critic(0).params().zero_grad();
  ASSERT_FALSE(agent.critic_optimizer(0).exp_avg_sq().allFinite());
}

TrainerConfig evaluating_loop(std::int64_t every) {
  TrainerConfig tc;
  tc.eval_every = every;
  tc.eval_episodes = 1;
  tc.eval_at_start = true;
  return tc;
}

TEST(TrainerState, SaveRefusesAStateItsLoaderWouldRefuseAndKeepsThePreviousFile) {
  const std::string path = ::testing::TempDir() + "trainer_state_unsavable.simba";
  Sac<float> agent(3, 1, tiny_sac_config());
  Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), simba_test::quiet_loop());
  t.train(40);
  t.save_checkpoint(path);
  const std::string good = slurp(path);
  ASSERT_FALSE(good.empty());

  t.train(50);
  overflow_second_moment(agent);
  try {
    t.save_checkpoint(path);
    FAIL() << "saved a state its loader refuses";
  } catch (const UnsavableStateError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("env step 50"), std::string::npos) << what;
    EXPECT_NE(what.find("critic0"), std::string::npos) << what;
    EXPECT_NE(what.find("exp_avg_sq"), std::string::npos) << what;
    EXPECT_NE(what.find("nothing was written"), std::string::npos) << what;
  }
  EXPECT_EQ(slurp(path), good) << "the last good checkpoint is kept";
  std::ostringstream stream;
  EXPECT_THROW(t.save_checkpoint(stream), UnsavableStateError);
  EXPECT_TRUE(stream.str().empty()) << "nothing written to the stream";
  EXPECT_THROW(t.check_state(), UnsavableStateError);
  EXPECT_THROW(save_agent(path, agent), UnsavableStateError);
  EXPECT_EQ(slurp(path), good);

  // The other direction: what was saved loads.
  Sac<float> fresh(3, 1, tiny_sac_config());
  Trainer<Pendulum> loaded(fresh, Pendulum(20), Pendulum(20), simba_test::quiet_loop());
  EXPECT_NO_THROW(loaded.load_checkpoint(path));
  EXPECT_EQ(loaded.env_steps(), 40);
  EXPECT_NO_THROW(loaded.check_state());
  std::remove(path.c_str());
}

TEST(TrainerState, AnEvaluationOfAnUnrepresentableStateStopsTheRunBeforeItsReport) {
  Sac<float> agent(3, 1, tiny_sac_config());
  std::vector<std::int64_t> reported;
  TrainerCallbacks cb;
  cb.on_report = [&](const TrainingReport& r) { reported.push_back(r.env_step); };
  Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), evaluating_loop(25), cb);
  t.train(30);
  overflow_second_moment(agent);
  EXPECT_THROW(t.train(50), UnsavableStateError);
  EXPECT_EQ(t.env_steps(), 50) << "the step is committed, its report is not";
  EXPECT_EQ(reported, (std::vector<std::int64_t>{0, 25}));
  EXPECT_EQ(t.last_report().env_step, 25);
}

TEST(TrainerState, AnInterruptedEvaluationIsMadeAgainBeforeTheNextStepAndAfterAResume) {
  const std::string path = ::testing::TempDir() + "trainer_state_interrupted.simba";
  // The uninterrupted run.
  std::vector<TrainingReport> straight;
  {
    Sac<float> agent(3, 1, tiny_sac_config());
    TrainerCallbacks cb;
    cb.on_report = [&](const TrainingReport& r) { straight.push_back(r); };
    Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), evaluating_loop(25), cb);
    t.train(100);
  }
  ASSERT_EQ(straight.size(), 5u);

  // Interrupted in the evaluation of step 50, saved, resumed in a fresh trainer.
  std::vector<TrainingReport> split;
  bool stop = false;
  {
    Sac<float> agent(3, 1, tiny_sac_config());
    TrainerCallbacks cb;
    cb.on_report = [&](const TrainingReport& r) { split.push_back(r); };
    cb.stop_requested = [&] { return stop; };
    Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), evaluating_loop(25), cb);
    t.train(49);
    stop = true;
    EXPECT_THROW(t.step(), TrainingInterrupted);
    EXPECT_EQ(t.env_steps(), 50);
    EXPECT_TRUE(t.report_pending());
    EXPECT_EQ(split.size(), 2u) << "steps 0 and 25";
    t.save_checkpoint(path);
  }
  {
    Sac<float> agent(3, 1, tiny_sac_config());
    TrainerCallbacks cb;
    cb.on_report = [&](const TrainingReport& r) { split.push_back(r); };
    Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), evaluating_loop(25), cb);
    t.load_checkpoint(path);
    EXPECT_TRUE(t.report_pending());
    t.train(100);
    EXPECT_FALSE(t.report_pending());
  }
  ASSERT_EQ(split.size(), straight.size());
  for (std::size_t i = 0; i < split.size(); ++i) {
    EXPECT_EQ(split[i].env_step, straight[i].env_step) << i;
    EXPECT_EQ(split[i].updates, straight[i].updates) << i;
    EXPECT_EQ(split[i].eval_return_mean, straight[i].eval_return_mean) << i;
    EXPECT_EQ(std::isnan(split[i].critic_loss), std::isnan(straight[i].critic_loss)) << i;
    if (!std::isnan(straight[i].critic_loss)) {
      EXPECT_EQ(split[i].critic_loss, straight[i].critic_loss) << i;
    }
  }
  std::remove(path.c_str());
}

TEST(TrainerState, APreviewReportLeavesTheWindowSoAResumedRunLogsTheSameMeans) {
  const std::string path = ::testing::TempDir() + "trainer_state_preview.simba";
  std::vector<TrainingReport> straight, split;
  {
    Sac<float> agent(3, 1, tiny_sac_config());
    TrainerCallbacks cb;
    cb.on_report = [&](const TrainingReport& r) { straight.push_back(r); };
    Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), evaluating_loop(25), cb);
    t.train(100);
  }
  TrainingReport preview;
  {
    Sac<float> agent(3, 1, tiny_sac_config());
    TrainerCallbacks cb;
    cb.on_report = [&](const TrainingReport& r) { split.push_back(r); };
    Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), evaluating_loop(25), cb);
    t.train(60);  // a run that ends off the grid
    preview = t.preview_report();
    EXPECT_EQ(preview.env_step, 60);
    EXPECT_EQ(t.last_report().env_step, 50) << "a preview is not stored";
    EXPECT_EQ(split.size(), 3u) << "nor given to on_report";
    t.save_checkpoint(path);
  }
  {
    Sac<float> agent(3, 1, tiny_sac_config());
    TrainerCallbacks cb;
    cb.on_report = [&](const TrainingReport& r) { split.push_back(r); };
    Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), evaluating_loop(25), cb);
    t.load_checkpoint(path);
    t.train(100);
  }
  EXPECT_TRUE(std::isfinite(preview.critic_loss));
  ASSERT_EQ(split.size(), straight.size());
  // The report at 75 averages the updates of steps 51-75 in both runs.
  for (std::size_t i = 0; i < split.size(); ++i) {
    EXPECT_EQ(split[i].env_step, straight[i].env_step) << i;
    EXPECT_EQ(split[i].eval_return_mean, straight[i].eval_return_mean) << i;
    if (!std::isnan(straight[i].critic_loss)) {
      EXPECT_EQ(split[i].critic_loss, straight[i].critic_loss) << i;
    }
    if (!std::isnan(straight[i].actor_loss)) {
      EXPECT_EQ(split[i].actor_loss, straight[i].actor_loss) << i;
    }
  }
  std::remove(path.c_str());
}

TEST(TrainerState, SaveAgentStreamsNothingForAnUnsavableAgent) {
  Sac<float> agent(3, 1, tiny_sac_config());
  std::ostringstream good;
  save_agent(good, agent);
  EXPECT_FALSE(good.str().empty());
  agent.actor().params().values()[0] = std::numeric_limits<float>::quiet_NaN();
  std::ostringstream bad;
  try {
    save_agent(bad, agent);
    FAIL() << "saved a NaN parameter";
  } catch (const UnsavableStateError& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite parameter"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(bad.str().empty());
}

}  // namespace
}  // namespace trainer_state_test
}  // namespace simba
