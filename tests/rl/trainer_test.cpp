// Tests of the training loop (include/simba/rl/trainer.hpp): RSNorm bookkeeping, warm-up, the
// replay-ratio accumulator, episode boundaries, evaluation, callbacks and determinism.
#include "simba/rl/trainer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/core/random.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "support/tiny_sac.hpp"

namespace simba {
namespace trainer_test {
namespace {

using envs::Pendulum;

using simba_test::quiet_loop;
using simba_test::tiny_sac_config;

// Observation [episode, step]; action 1-D. Odd episodes terminate on their 3rd step, even ones are
// truncated by the time limit of 5 steps. Reward = step index after the step.
class ScriptedEnv {
 public:
  Index observation_dim() const { return 2; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return 5; }
  bool can_terminate() const { return true; }
  void reset(Rng&, Eigen::VectorXd& observation) {
    ++episode_;
    step_ = 0;
    write();
    observation = obs_;
  }
  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action,
                        Eigen::VectorXd& observation) {
    if (action.size() != 1 || std::abs(action[0]) > 1) throw std::invalid_argument("action");
    ++step_;
    write();
    const bool terminated = episode_ % 2 == 1 && step_ == 3;
    const bool truncated = step_ == 5;
    observation = obs_;
    return envs::StepResult{static_cast<double>(step_), terminated, truncated};
  }

 private:
  void write() {
    obs_[0] = episode_;
    obs_[1] = step_;
  }
  int episode_ = -1;
  int step_ = 0;
  Eigen::VectorXd obs_ = Eigen::VectorXd::Zero(2);
};

template <typename Env>
std::vector<std::int64_t> updates_after_each_step(Trainer<Env>& t, int steps) {
  std::vector<std::int64_t> counts;
  for (int i = 0; i < steps; ++i) {
    t.step();
    counts.push_back(t.updates());
  }
  return counts;
}

TEST(Trainer, RsnormSeesEachActedObservationOnceIncludingWarmupAndNeverEvaluation) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 30;
  Sac<float> agent(3, 1, c);
  TrainerConfig tc;
  tc.eval_every = 25;  // evaluations inside warm-up and after it
  tc.eval_episodes = 2;
  tc.eval_at_start = true;
  Trainer<Pendulum> t(agent, Pendulum(40), Pendulum(40), tc);

  RunningNorm<float> expected("rsnorm", 3);
  const int steps = 100;  // 2.5 episodes: resets included
  for (int i = 0; i < steps; ++i) {
    expected.update(t.observation().cast<float>());
    t.step();
  }
  (void)t.evaluate();
  (void)t.report();
  EXPECT_EQ(agent.rsnorm().count(), RunningNorm<float>::kInitialCount + steps);
  for (Index i = 0; i < 3; ++i) {
    EXPECT_EQ(agent.rsnorm().mean()[i], expected.mean()[i]) << i;
    EXPECT_EQ(agent.rsnorm().var()[i], expected.var()[i]) << i;
  }
}

TEST(Trainer, NoUpdatesDuringWarmupAndWarmupActionsAreUniformFromTheTrainerEngine) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 60;
  Sac<float> agent(3, 1, c);
  const std::uint32_t initial = parameter_checksum(agent);
  const std::string agent_engine = rng_state(agent.rng());
  Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), quiet_loop());
  const auto counts = updates_after_each_step(t, 60);
  for (const auto n : counts) EXPECT_EQ(n, 0);
  EXPECT_EQ(parameter_checksum(agent), initial);
  EXPECT_EQ(agent.actor_optimizer().step_count(), 0);
  EXPECT_EQ(rng_state(agent.rng()), agent_engine) << "warm-up must not sample the policy";
  ASSERT_EQ(t.buffer().size(), 60);
  const auto actions = t.buffer().actions().leftCols(60);
  EXPECT_LE(actions.maxCoeff(), 1.0f);
  EXPECT_GE(actions.minCoeff(), -1.0f);
  EXPECT_GT(actions.maxCoeff(), 0.5f);
  EXPECT_LT(actions.minCoeff(), -0.5f);

  t.step();  // the first policy step: one update, the agent's engine is used
  EXPECT_EQ(t.updates(), 1);
  EXPECT_NE(parameter_checksum(agent), initial);
  EXPECT_NE(rng_state(agent.rng()), agent_engine);
}

TEST(Trainer, WarmupActionRepeatHoldsEachUniformDrawForThatManySteps) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 60;
  c.warmup_action_repeat = 7;
  Sac<float> agent(3, 1, c);
  Trainer<Pendulum> t(agent, Pendulum(25), Pendulum(25), quiet_loop());  // episodes end mid-block
  t.train(60);
  const auto actions = t.buffer().actions().leftCols(60);
  for (Index i = 0; i < 60; ++i) {
    if (i % 7 == 0) {
      if (i > 0) {
        EXPECT_NE(actions(0, i), actions(0, i - 1)) << "a new draw at step " << i;
      }
    } else {
      EXPECT_EQ(actions(0, i), actions(0, i - 1)) << "held at step " << i;
    }
  }
  // One draw of the trainer engine per block, in order: 9 of them for 60 steps.
  Rng engine(derive_seed(c.seed, 1));
  for (Index block = 0; block < 9; ++block)
    EXPECT_EQ(actions(0, 7 * block), static_cast<float>(uniform(engine, -1.0, 1.0)))
        << "block " << block;
  SacConfig bad = c;
  bad.warmup_action_repeat = 0;
  EXPECT_THROW(Sac<float>(3, 1, bad), std::invalid_argument);
}

TEST(Trainer, ReplayRatioHalfUpdatesEveryOtherStep) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 10;
  c.replay_ratio = 0.5;
  Sac<float> agent(3, 1, c);
  Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), quiet_loop());
  const auto counts = updates_after_each_step(t, 30);
  for (int i = 0; i < 30; ++i) {
    const int steps = i + 1;
    const std::int64_t want = steps <= 10 ? 0 : (steps - 10) / 2;
    EXPECT_EQ(counts[static_cast<std::size_t>(i)], want) << "after " << steps << " steps";
  }
  EXPECT_EQ(t.replay_accumulator(), 0.0);
  t.step();
  EXPECT_EQ(t.replay_accumulator(), 0.5);
}

TEST(Trainer, ReplayRatioTwoUpdatesTwicePerStep) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 10;
  c.replay_ratio = 2.0;
  Sac<float> agent(3, 1, c);
  Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), quiet_loop());
  const auto counts = updates_after_each_step(t, 20);
  for (int i = 0; i < 20; ++i) {
    const int steps = i + 1;
    EXPECT_EQ(counts[static_cast<std::size_t>(i)], steps <= 10 ? 0 : 2 * (steps - 10))
        << "after " << steps << " steps";
  }
}

TEST(Trainer, FractionalReplayRatioKeepsItsLongRunAverage) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 5;
  c.replay_ratio = 0.3;
  Sac<float> agent(3, 1, c);
  Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), quiet_loop());
  const auto counts = updates_after_each_step(t, 105);
  for (int i = 0; i < 105; ++i) {
    const double ideal = 0.3 * std::max(0, i + 1 - 5);
    EXPECT_LE(std::abs(static_cast<double>(counts[static_cast<std::size_t>(i)]) - ideal), 1.0);
  }
  EXPECT_GE(t.replay_accumulator(), 0.0);
  EXPECT_LT(t.replay_accumulator(), 1.0);
}

TEST(Trainer, StoresBothFlagsKeepsTheFinalObservationAndResetsAfterEitherEnd) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 100;  // random actions only: this test is about the bookkeeping
  Sac<float> agent(2, 1, c);
  std::vector<EpisodeReport> episodes;
  TrainerCallbacks cb;
  cb.on_episode = [&](const EpisodeReport& e) { episodes.push_back(e); };
  Trainer<ScriptedEnv> t(agent, ScriptedEnv(), ScriptedEnv(), quiet_loop(), cb);
  // Episodes: 0 truncated after 5 steps, 1 terminated after 3, 2 truncated after 5.
  for (int i = 0; i < 13; ++i) t.step();
  const auto& b = t.buffer();
  ASSERT_EQ(b.size(), 13);
  const std::vector<int> episode = {0, 0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2};
  const std::vector<int> step = {0, 1, 2, 3, 4, 0, 1, 2, 0, 1, 2, 3, 4};
  for (Index i = 0; i < 13; ++i) {
    const auto k = static_cast<std::size_t>(i);
    EXPECT_EQ(b.observations()(0, i), episode[k]) << i;
    EXPECT_EQ(b.observations()(1, i), step[k]) << i;
    // next_obs is the observation the step returned, also on the last step of an episode.
    EXPECT_EQ(b.next_observations()(0, i), episode[k]) << i;
    EXPECT_EQ(b.next_observations()(1, i), step[k] + 1) << i;
    EXPECT_EQ(b.terminations()(0, i), i == 7 ? 1.0f : 0.0f) << i;
    EXPECT_EQ(b.truncations()(0, i), i == 4 || i == 12 ? 1.0f : 0.0f) << i;
  }
  ASSERT_EQ(episodes.size(), 3u);
  EXPECT_EQ(episodes[0].length, 5);
  EXPECT_FALSE(episodes[0].terminated);
  EXPECT_EQ(episodes[0].episode_return, 1 + 2 + 3 + 4 + 5);
  EXPECT_EQ(episodes[1].length, 3);
  EXPECT_TRUE(episodes[1].terminated);
  EXPECT_EQ(episodes[1].env_step, 8);
  EXPECT_EQ(t.episodes(), 3);
  EXPECT_EQ(t.observation()[0], 3);  // the loop acts next from the fresh episode's observation
  EXPECT_EQ(t.observation()[1], 0);
}

TEST(Trainer, SameSeedGivesBitIdenticalRunsAndAnotherSeedDoesNot) {
  const auto run = [](std::uint64_t seed) {
    auto agent = std::make_unique<Sac<float>>(3, 1, tiny_sac_config(seed));
    Trainer<Pendulum> t(*agent, Pendulum(50), Pendulum(50), quiet_loop());
    t.train(120);
    EXPECT_EQ(t.updates(), 100);
    return agent;
  };
  const auto a = run(3), b = run(3), other = run(4);
  EXPECT_EQ(a->actor().params().values(), b->actor().params().values());
  EXPECT_EQ(a->critic(0).params().values(), b->critic(0).params().values());
  EXPECT_EQ(a->target_critic(0).params().values(), b->target_critic(0).params().values());
  EXPECT_EQ(a->temperature().values(), b->temperature().values());
  EXPECT_EQ(parameter_checksum(*a), parameter_checksum(*b));
  EXPECT_NE(parameter_checksum(*a), parameter_checksum(*other));
}

TEST(Trainer, EvaluationIsDeterministicOnTheSeparateEnvAndChangesNothingOfTraining) {
  Sac<float> agent(3, 1, tiny_sac_config());
  TrainerConfig tc = quiet_loop();
  tc.eval_episodes = 3;
  Trainer<Pendulum> t(agent, Pendulum(30), Pendulum(30), tc);
  t.train(45);  // mid-episode, after some updates

  const std::uint32_t params = parameter_checksum(agent);
  const std::string engines = rng_state(agent.rng()) + rng_state(t.rng()) + rng_state(t.env_rng());
  const Eigen::VectorXd obs = t.observation();
  const envs::PendulumState state = t.train_env().state();
  const double count = agent.rsnorm().count();

  const EvalResult first = t.evaluate();
  const EvalResult second = t.evaluate();
  ASSERT_EQ(first.returns.size(), 3u);
  EXPECT_EQ(first.returns, second.returns);

  // The same episodes by hand: deterministic actions, resets from the evaluation seed.
  Rng rng(derive_seed(agent.config().seed, 3));
  Pendulum env(30);
  double sum = 0;
  for (int e = 0; e < 3; ++e) {
    Eigen::VectorXd o(3);
    env.reset(rng, o);
    double total = 0;
    for (;;) {
      const auto r = env.step(agent.act(o, true), o);
      total += r.reward;
      if (r.truncated) break;
    }
    EXPECT_EQ(first.returns[static_cast<std::size_t>(e)], total) << e;
    sum += total;
  }
  EXPECT_DOUBLE_EQ(first.mean, sum / 3);
  double sq = 0;
  for (const double v : first.returns) sq += (v - first.mean) * (v - first.mean);
  EXPECT_DOUBLE_EQ(first.std, std::sqrt(sq / 3));

  EXPECT_EQ(parameter_checksum(agent), params);
  EXPECT_EQ(rng_state(agent.rng()) + rng_state(t.rng()) + rng_state(t.env_rng()), engines);
  EXPECT_EQ(t.observation(), obs);
  EXPECT_EQ(t.train_env().state().theta, state.theta);
  EXPECT_EQ(t.train_env().elapsed_steps(), 45 - 30);
  EXPECT_EQ(agent.rsnorm().count(), count);
  EXPECT_EQ(t.env_steps(), 45);
}

TEST(Trainer, ReportsAfterEveryEvaluationIntervalWithWindowMeans) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 30;
  Sac<float> agent(3, 1, c);
  TrainerConfig tc;
  tc.eval_every = 25;
  tc.eval_episodes = 1;
  tc.eval_at_start = true;
  std::vector<TrainingReport> reports;
  TrainerCallbacks cb;
  cb.on_report = [&](const TrainingReport& r) { reports.push_back(r); };
  Trainer<Pendulum> t(agent, Pendulum(20), Pendulum(20), tc, cb);
  t.train(100);
  ASSERT_EQ(reports.size(), 5u);
  for (std::size_t i = 0; i < reports.size(); ++i)
    EXPECT_EQ(reports[i].env_step, static_cast<std::int64_t>(25 * i));
  EXPECT_EQ(reports[1].updates, 0);
  EXPECT_TRUE(std::isnan(reports[1].critic_loss)) << "no updates in the window";
  EXPECT_EQ(reports[2].updates, 20);
  EXPECT_TRUE(std::isfinite(reports[2].critic_loss));
  EXPECT_GT(reports[2].alpha, 0);
  EXPECT_EQ(reports[4].updates, 70);
  EXPECT_GE(reports[4].wall_seconds, reports[3].wall_seconds);
  EXPECT_EQ(t.last_report().env_step, 100);
  // Training episodes of 20 steps: 5 of them in 100 steps.
  EXPECT_EQ(t.episodes(), 5);
}

TEST(Trainer, PeriodicCheckpointsAreWrittenAndAnnounced) {
  const std::string path = ::testing::TempDir() + "trainer_test_periodic.simba";
  std::remove(path.c_str());
  TrainerConfig tc = quiet_loop();
  tc.checkpoint_every = 40;
  tc.checkpoint_path = path;
  std::vector<std::int64_t> saved_at;
  Sac<float> agent(3, 1, tiny_sac_config());
  Trainer<Pendulum>* self = nullptr;
  TrainerCallbacks cb;
  cb.on_checkpoint = [&](const std::string& p) {
    EXPECT_EQ(p, path);
    saved_at.push_back(self->env_steps());
  };
  Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), tc, cb);
  self = &t;
  t.train(100);
  EXPECT_EQ(saved_at, (std::vector<std::int64_t>{40, 80}));
  const CheckpointReader reader(path);
  EXPECT_TRUE(reader.has_section("trainer.state"));
  EXPECT_TRUE(reader.has_section("sac.actor.parameters"));
  std::remove(path.c_str());
}

TEST(Trainer, RejectsEnvironmentsOfOtherDimensionsAndBadSettings) {
  Sac<float> agent(4, 1, tiny_sac_config());
  EXPECT_THROW(Trainer<Pendulum>(agent, Pendulum(), Pendulum(), quiet_loop()),
               std::invalid_argument);
  Sac<float> good(3, 1, tiny_sac_config());
  TrainerConfig tc = quiet_loop();
  tc.eval_episodes = 0;
  EXPECT_THROW(Trainer<Pendulum>(good, Pendulum(), Pendulum(), tc), std::invalid_argument);
  tc = quiet_loop();
  tc.checkpoint_every = 10;  // without a path
  EXPECT_THROW(Trainer<Pendulum>(good, Pendulum(), Pendulum(), tc), std::invalid_argument);
}

TEST(Trainer, DeriveSeedSeparatesStreams) {
  EXPECT_NE(derive_seed(0, 1), derive_seed(0, 2));
  EXPECT_NE(derive_seed(0, 1), derive_seed(1, 1));
  EXPECT_EQ(derive_seed(5, 3), derive_seed(5, 3));
}

// --- Issue 9: bounded inputs, all-or-nothing steps.

// `--steps 20 --warmup 10 --replay-ratio 1e17` never returned: the accumulator stopped changing
// at 2^53. Now the ratio is refused naming the limit, and the largest allowed ratio runs exactly
// its updates.
TEST(TrainerBounds, ReplayRatio1e17IsRefusedAndTheMaximumRunsItsUpdatesExactly) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 10;
  c.replay_ratio = 1e17;
  try {
    Sac<float> agent(3, 1, c);
    Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), quiet_loop());
    t.train(20);
    ADD_FAILURE() << "replay_ratio 1e17 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("replay_ratio must be in [0, 1024], got 1e+17"),
              std::string::npos)
        << e.what();
  }
  c.replay_ratio = SacConfig::kMaxReplayRatio;
  c.batch_size = 4;
  Sac<float> agent(3, 1, c);
  Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), quiet_loop());
  t.train(12);
  EXPECT_EQ(t.updates(), 2 * 1024);
  EXPECT_EQ(t.replay_accumulator(), 0.0);
}

// `--eval-episodes 4294967297` ran 1 episode (static_cast<int>); the field is now 64-bit and
// bounded.
TEST(TrainerBounds, EvalEpisodesBeyondTheLimitAreRefusedNotTruncated) {
  Sac<float> agent(3, 1, tiny_sac_config());
  TrainerConfig tc = quiet_loop();
  tc.eval_episodes = 4294967297;
  try {
    Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), tc);
    ADD_FAILURE() << "eval_episodes 4294967297 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("eval_episodes must be in [1, 1000000], got 4294967297"),
              std::string::npos)
        << e.what();
  }
}

// A copyable task whose next step can be made faulty through a switch shared by all copies (so
// that the trainer's rollback of the environment does not also undo the fault): observation
// [x, t], reward -x^2, truncated after 7 steps.
class FaultyEnv {
 public:
  enum Fault { kNone, kNanReward, kHugeObservation, kNanReset };
  explicit FaultyEnv(std::shared_ptr<Fault> fault) : fault_(std::move(fault)) {}
  Index observation_dim() const { return 2; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return 7; }
  bool can_terminate() const { return false; }
  void reset(Rng& rng, Eigen::VectorXd& observation) {
    t_ = 0;
    x_ = uniform(rng, -1.0, 1.0);
    write();
    if (*fault_ == kNanReset) obs_[0] = std::numeric_limits<double>::quiet_NaN();
    observation = obs_;
  }
  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action,
                        Eigen::VectorXd& observation) {
    ++t_;
    ++total_steps_;
    x_ = 0.9 * x_ + 0.1 * action[0];
    write();
    double reward = -x_ * x_;
    if (*fault_ == kNanReward) reward = std::numeric_limits<double>::quiet_NaN();
    if (*fault_ == kHugeObservation) obs_[0] = 1e39;  // finite in double, not in float
    observation = obs_;
    return envs::StepResult{reward, false, t_ == 7};
  }
  int total_steps() const { return total_steps_; }
  int elapsed() const { return t_; }
  double x() const { return x_; }

 private:
  void write() {
    obs_[0] = x_;
    obs_[1] = t_;
  }
  std::shared_ptr<Fault> fault_;
  double x_ = 0;
  int t_ = 0, total_steps_ = 0;
  Eigen::VectorXd obs_ = Eigen::VectorXd::Zero(2);
};

// Everything of a trainer that one step can change.
struct TrainerSnapshot {
  int env_total = 0, env_elapsed = 0;
  double env_x = 0;
  Eigen::VectorXd mean, var;
  double count = 0;
  Index buffer_size = 0, buffer_position = 0;
  Eigen::MatrixXf buffer_obs, buffer_next_obs, buffer_actions;
  Eigen::RowVectorXf buffer_rewards;
  std::int64_t env_steps = 0, episodes = 0, updates = 0;
  double accumulator = 0;
  Eigen::VectorXd observation;
  Rng rng, env_rng, agent_rng;
  Eigen::VectorXf actor;
};

TrainerSnapshot snapshot(Trainer<FaultyEnv>& t) {
  TrainerSnapshot s;
  s.env_total = t.train_env().total_steps();
  s.env_elapsed = t.train_env().elapsed();
  s.env_x = t.train_env().x();
  s.mean = t.agent().rsnorm().mean();
  s.var = t.agent().rsnorm().var();
  s.count = t.agent().rsnorm().count();
  s.buffer_size = t.buffer().size();
  s.buffer_position = t.buffer().position();
  s.buffer_obs = t.buffer().observations();
  s.buffer_next_obs = t.buffer().next_observations();
  s.buffer_actions = t.buffer().actions();
  s.buffer_rewards = t.buffer().rewards();
  s.env_steps = t.env_steps();
  s.episodes = t.episodes();
  s.updates = t.updates();
  s.accumulator = t.replay_accumulator();
  s.observation = t.observation();
  s.rng = t.rng();
  s.env_rng = t.env_rng();
  s.agent_rng = t.agent().rng();
  s.actor = t.agent().actor().params().values();
  return s;
}

void expect_same(const TrainerSnapshot& a, const TrainerSnapshot& b) {
  EXPECT_EQ(a.env_total, b.env_total);
  EXPECT_EQ(a.env_elapsed, b.env_elapsed);
  EXPECT_EQ(a.env_x, b.env_x);
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.var, b.var);
  EXPECT_EQ(a.count, b.count);
  EXPECT_EQ(a.buffer_size, b.buffer_size);
  EXPECT_EQ(a.buffer_position, b.buffer_position);
  EXPECT_EQ(a.buffer_obs, b.buffer_obs);
  EXPECT_EQ(a.buffer_next_obs, b.buffer_next_obs);
  EXPECT_EQ(a.buffer_actions, b.buffer_actions);
  EXPECT_EQ(a.buffer_rewards, b.buffer_rewards);
  EXPECT_EQ(a.env_steps, b.env_steps);
  EXPECT_EQ(a.episodes, b.episodes);
  EXPECT_EQ(a.updates, b.updates);
  EXPECT_EQ(a.accumulator, b.accumulator);
  EXPECT_EQ(a.observation, b.observation);
  EXPECT_TRUE(a.rng == b.rng);
  EXPECT_TRUE(a.env_rng == b.env_rng);
  EXPECT_TRUE(a.agent_rng == b.agent_rng);
  EXPECT_EQ(a.actor, b.actor);
}

// `Trainer::step` on a NaN reward threw with the environment stepped and RSNorm updated but the
// step counter not. A refused step now changes nothing, in warm-up and while training, and a run
// whose faulty step was refused continues bit for bit like one that never met the fault.
TEST(TrainerBounds, ARefusedStepLeavesTheTrainerItsAgentAndTheEnvironmentUnchanged) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 10;
  c.replay_ratio = 0.5;
  const auto fault = std::make_shared<FaultyEnv::Fault>(FaultyEnv::kNone);
  const auto never = std::make_shared<FaultyEnv::Fault>(FaultyEnv::kNone);
  Sac<float> agent(2, 1, c), reference_agent(2, 1, c);
  static_assert(Trainer<FaultyEnv>::kEnvRollback);
  Trainer<FaultyEnv> t(agent, FaultyEnv(fault), FaultyEnv(fault), quiet_loop());
  Trainer<FaultyEnv> reference(reference_agent, FaultyEnv(never), FaultyEnv(never), quiet_loop());
  for (const std::int64_t at : {5, 9, 15, 24}) {  // warm-up, last warm-up step, training
    t.train(at);
    reference.train(at);
    for (const auto kind : {FaultyEnv::kNanReward, FaultyEnv::kHugeObservation}) {
      const TrainerSnapshot before = snapshot(t);
      *fault = kind;
      try {
        t.step();
        ADD_FAILURE() << "faulty step accepted at " << at;
      } catch (const std::domain_error& e) {
        EXPECT_NE(std::string(e.what()).find("Trainer::step"), std::string::npos) << e.what();
      }
      *fault = FaultyEnv::kNone;
      expect_same(snapshot(t), before);
    }
  }
  t.train(40);
  reference.train(40);
  expect_same(snapshot(t), snapshot(reference));
}

// Rollback of the environment is an option: off, a refused step leaves the environment advanced
// (no copy is taken) and everything else of the trainer as it was.
TEST(TrainerBounds, WithoutEnvironmentRollbackARefusedStepLeavesOnlyTheEnvironmentAdvanced) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 10;
  const auto fault = std::make_shared<FaultyEnv::Fault>(FaultyEnv::kNone);
  Sac<float> agent(2, 1, c);
  TrainerConfig tc = quiet_loop();
  tc.rollback_environment = false;
  Trainer<FaultyEnv> t(agent, FaultyEnv(fault), FaultyEnv(fault), tc);
  t.train(5);
  TrainerSnapshot before = snapshot(t);
  *fault = FaultyEnv::kNanReward;
  EXPECT_THROW(t.step(), std::domain_error);
  *fault = FaultyEnv::kNone;
  TrainerSnapshot after = snapshot(t);
  EXPECT_EQ(after.env_total, before.env_total + 1) << "the environment stepped and stays so";
  after.env_total = before.env_total;
  after.env_elapsed = before.env_elapsed;
  after.env_x = before.env_x;
  expect_same(after, before);
}

// An environment whose reset() returned NaN was reported by the agent's RSNorm at the next step,
// with the episode's last transition already stored. The reset is now checked before the step
// commits, and the message names it.
TEST(TrainerBounds, ANonFiniteResetIsRefusedNamingTheResetAndLeavesTheTrainerUnchanged) {
  SacConfig c = tiny_sac_config();
  c.warmup_steps = 10;
  const auto fault = std::make_shared<FaultyEnv::Fault>(FaultyEnv::kNone);
  const auto never = std::make_shared<FaultyEnv::Fault>(FaultyEnv::kNone);
  Sac<float> agent(2, 1, c), reference_agent(2, 1, c);
  Trainer<FaultyEnv> t(agent, FaultyEnv(fault), FaultyEnv(never), quiet_loop());
  Trainer<FaultyEnv> reference(reference_agent, FaultyEnv(never), FaultyEnv(never), quiet_loop());
  for (const std::int64_t end : {6, 13}) {  // the steps before the 7-step episodes' last ones
    t.train(end);
    reference.train(end);
    const TrainerSnapshot before = snapshot(t);
    *fault = FaultyEnv::kNanReset;
    try {
      t.step();
      ADD_FAILURE() << "a NaN reset accepted after step " << end + 1;
    } catch (const std::domain_error& e) {
      const std::string what = e.what();
      EXPECT_NE(
          what.find("the training environment's reset() after env step " + std::to_string(end + 1)),
          std::string::npos)
          << what;
      EXPECT_EQ(what.find("RunningNorm"), std::string::npos) << what;
    }
    *fault = FaultyEnv::kNone;
    expect_same(snapshot(t), before);
  }
  t.train(30);
  reference.train(30);
  expect_same(snapshot(t), snapshot(reference));
}

// A non-finite evaluation observation or reward names the evaluation environment, not the
// agent's input check.
TEST(TrainerBounds, ANonFiniteEvaluationNamesTheEvaluationEnvironment) {
  const auto fault = std::make_shared<FaultyEnv::Fault>(FaultyEnv::kNone);
  const auto never = std::make_shared<FaultyEnv::Fault>(FaultyEnv::kNone);
  Sac<float> agent(2, 1, tiny_sac_config());
  TrainerConfig tc = quiet_loop();
  tc.eval_every = 10;
  Trainer<FaultyEnv> t(agent, FaultyEnv(never), FaultyEnv(fault), tc);
  t.train(5);
  for (const auto kind : {FaultyEnv::kNanReset, FaultyEnv::kNanReward}) {
    *fault = kind;
    try {
      (void)t.evaluate();
      ADD_FAILURE() << "a non-finite evaluation accepted";
    } catch (const std::domain_error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(kind == FaultyEnv::kNanReset
                              ? "the evaluation environment's reset() returned an observation"
                              : "the evaluation environment's step() returned a reward"),
                std::string::npos)
          << what;
      EXPECT_NE(what.find("in the evaluation of env step 5"), std::string::npos) << what;
    }
  }
  *fault = FaultyEnv::kNone;
  EXPECT_NO_THROW(t.train(10));
}

}  // namespace
}  // namespace trainer_test
}  // namespace simba
