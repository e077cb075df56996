// Tests of whole-agent and whole-training checkpoints (include/simba/rl/agent_checkpoint.hpp,
// replay_checkpoint.hpp and Trainer::save_checkpoint / load_checkpoint): exact resume, refusal of
// other configurations, environments and damaged files, with the running objects left untouched.
#include "simba/rl/agent_checkpoint.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/rl/envs/lqr_distractor.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/trainer.hpp"

namespace simba {
namespace {

using envs::LqrDistractor;
using envs::Pendulum;

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "agent_checkpoint_test_" + name;
}

SacConfig small_config(int num_critics = 1) {
  SacConfig c;
  c.actor = {"simba", 8, 1};
  c.critic = {"mlp", 16, 2};
  c.num_critics = num_critics;
  c.gamma = 0.99;
  c.batch_size = 16;
  c.buffer_capacity = 120;  // smaller than the runs below: the ring wraps around
  c.warmup_steps = 40;
  c.replay_ratio = 0.5;
  c.actor_lr = c.critic_lr = c.temperature_lr = 1e-3;
  c.seed = 11;
  return c;
}

TrainerConfig loop_config() {
  TrainerConfig t;
  t.eval_every = 50;
  t.eval_episodes = 1;
  return t;
}

// Everything a resumed run depends on, compared bit for bit.
template <typename Env>
void expect_same_training_state(Trainer<Env>& a, Trainer<Env>& b) {
  const Sac<float>& x = a.agent();
  const Sac<float>& y = b.agent();
  EXPECT_EQ(x.actor().params().values(), y.actor().params().values());
  for (int i = 0; i < x.num_critics(); ++i) {
    EXPECT_EQ(x.critic(i).params().values(), y.critic(i).params().values()) << i;
    EXPECT_EQ(x.target_critic(i).params().values(), y.target_critic(i).params().values()) << i;
    EXPECT_EQ(a.agent().critic_optimizer(i).exp_avg_sq(),
              b.agent().critic_optimizer(i).exp_avg_sq());
  }
  EXPECT_EQ(x.temperature().values(), y.temperature().values());
  EXPECT_EQ(a.agent().actor_optimizer().exp_avg(), b.agent().actor_optimizer().exp_avg());
  EXPECT_EQ(a.agent().temperature_optimizer().step_count(),
            b.agent().temperature_optimizer().step_count());
  EXPECT_EQ(x.rsnorm().mean(), y.rsnorm().mean());
  EXPECT_EQ(x.rsnorm().var(), y.rsnorm().var());
  EXPECT_EQ(x.rsnorm().count(), y.rsnorm().count());
  EXPECT_EQ(rng_state(a.agent().rng()), rng_state(b.agent().rng()));
  EXPECT_EQ(x.updates(), y.updates());
  EXPECT_EQ(a.env_steps(), b.env_steps());
  EXPECT_EQ(a.episodes(), b.episodes());
  EXPECT_EQ(a.replay_accumulator(), b.replay_accumulator());
  EXPECT_EQ(rng_state(a.rng()), rng_state(b.rng()));
  EXPECT_EQ(rng_state(a.env_rng()), rng_state(b.env_rng()));
  EXPECT_EQ(a.observation(), b.observation());
  EXPECT_EQ(a.buffer().size(), b.buffer().size());
  EXPECT_EQ(a.buffer().position(), b.buffer().position());
  EXPECT_EQ(a.buffer().observations(), b.buffer().observations());
  EXPECT_EQ(a.buffer().rewards(), b.buffer().rewards());
  EXPECT_EQ(parameter_checksum(x), parameter_checksum(y));
}

// 2N steps in one go == N steps, save, load into a fresh agent and trainer, N more steps.
template <typename Env>
void check_resume_equivalence(const SacConfig& config, const std::function<Env()>& make_env,
                              const std::string& name, double accumulator_at_save = 0.5,
                              std::int64_t min_updates = 101) {
  const int n = 151;  // odd: the accumulator holds 0.5 at the save; mid-episode; buffer wrapped
  Sac<float> straight_agent(make_env().observation_dim(), make_env().action_dim(), config);
  Trainer<Env> straight(straight_agent, make_env(), make_env(), loop_config());
  straight.train(2 * n);

  const std::string path = temp_path(name);
  {
    Sac<float> first_agent(make_env().observation_dim(), make_env().action_dim(), config);
    Trainer<Env> first(first_agent, make_env(), make_env(), loop_config());
    first.train(n);
    ASSERT_EQ(first.replay_accumulator(), accumulator_at_save);
    first.save_checkpoint(path);
  }
  Sac<float> resumed_agent(make_env().observation_dim(), make_env().action_dim(), config);
  Trainer<Env> resumed(resumed_agent, make_env(), make_env(), loop_config());
  resumed.load_checkpoint(path);
  EXPECT_EQ(resumed.env_steps(), n);
  EXPECT_EQ(resumed.replay_accumulator(), accumulator_at_save);
  resumed.train(2 * n);
  EXPECT_GE(resumed_agent.updates(), min_updates) << "the resumed run must train";
  expect_same_training_state(straight, resumed);
  std::remove(path.c_str());
}

TEST(AgentCheckpoint, ResumedTrainingIsBitIdenticalToAnUninterruptedRun) {
  check_resume_equivalence<Pendulum>(
      small_config(), [] { return Pendulum(60); }, "resume_pendulum");
}

TEST(AgentCheckpoint, ResumeRestoresAnEnvironmentsOwnNoiseEngineAndTwoCritics) {
  check_resume_equivalence<LqrDistractor>(
      small_config(2), [] { return LqrDistractor(2, 3, 70); }, "resume_lqr");
}

TEST(AgentCheckpoint, ResumeInsideAHeldWarmupActionIsBitIdentical) {
  SacConfig c = small_config();
  c.warmup_steps = 200;        // the save at step 151 is inside the warm-up,
  c.warmup_action_repeat = 7;  // 4 steps into a held action
  check_resume_equivalence<Pendulum>(
      c, [] { return Pendulum(60); }, "resume_held_warmup", 0.0, /*min_updates=*/51);
}

TEST(AgentCheckpoint, AgentAloneRoundTripsEveryPiece) {
  Sac<float> agent(3, 1, small_config(2));
  Trainer<Pendulum> t(agent, Pendulum(), Pendulum(), loop_config());
  t.train(90);
  const std::string path = temp_path("agent_only");
  save_agent(path, agent);

  Sac<float> copy(3, 1, small_config(2));
  ASSERT_NE(parameter_checksum(copy), parameter_checksum(agent));
  load_agent(path, copy);
  EXPECT_EQ(parameter_checksum(copy), parameter_checksum(agent));
  EXPECT_EQ(copy.updates(), agent.updates());
  EXPECT_EQ(copy.alpha(), agent.alpha());
  EXPECT_EQ(copy.rsnorm().mean(), agent.rsnorm().mean());
  EXPECT_EQ(copy.critic_optimizer(1).step_count(), agent.critic_optimizer(1).step_count());
  EXPECT_EQ(copy.temperature_optimizer().exp_avg(), agent.temperature_optimizer().exp_avg());

  // Both continue identically: same batch, same engine state.
  Matrix<float> obs = Matrix<float>::Random(3, 16), act = Matrix<float>::Random(1, 16),
                rew = Matrix<float>::Random(1, 16), next = Matrix<float>::Random(3, 16),
                term = Matrix<float>::Zero(1, 16);
  agent.update(obs, act, rew, next, term);
  copy.update(obs, act, rew, next, term);
  EXPECT_EQ(parameter_checksum(copy), parameter_checksum(agent));
  EXPECT_EQ(copy.act(obs.col(0).cast<double>(), false),
            agent.act(obs.col(0).cast<double>(), false));

  // A trainer checkpoint holds the agent's sections too.
  const std::string full = temp_path("agent_from_trainer");
  t.save_checkpoint(full);
  Sac<float> from_trainer(3, 1, small_config(2));
  load_agent(full, from_trainer);
  EXPECT_EQ(from_trainer.updates(), t.updates());
  std::remove(path.c_str());
  std::remove(full.c_str());
}

// A trained trainer and a snapshot of what a refused load must leave alone.
struct Snapshot {
  std::uint32_t params;
  std::int64_t steps, updates, opt_steps;
  double count, accumulator;
  std::string engines;
  Eigen::VectorXd obs;
  Index buffer_size;

  template <typename Env>
  static Snapshot of(Trainer<Env>& t) {
    return {parameter_checksum(t.agent()),
            t.env_steps(),
            t.updates(),
            t.agent().actor_optimizer().step_count(),
            t.agent().rsnorm().count(),
            t.replay_accumulator(),
            rng_state(t.agent().rng()) + rng_state(t.rng()) + rng_state(t.env_rng()),
            t.observation(),
            t.buffer().size()};
  }
};

void expect_unchanged(const Snapshot& a, const Snapshot& b) {
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.updates, b.updates);
  EXPECT_EQ(a.opt_steps, b.opt_steps);
  EXPECT_EQ(a.count, b.count);
  EXPECT_EQ(a.accumulator, b.accumulator);
  EXPECT_EQ(a.engines, b.engines);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.buffer_size, b.buffer_size);
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<char>& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

CheckpointError::Kind load_error(Trainer<Pendulum>& t, const std::string& path,
                                 std::string* message = nullptr) {
  try {
    t.load_checkpoint(path);
  } catch (const CheckpointError& e) {
    if (message != nullptr) *message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << "the checkpoint was accepted";
  return CheckpointError::Kind::kIo;
}

TEST(AgentCheckpoint, DamagedFilesAreRefusedAndTheRunningTrainerIsUntouched) {
  const std::string good = temp_path("good");
  {
    Sac<float> agent(3, 1, small_config());
    Trainer<Pendulum> t(agent, Pendulum(60), Pendulum(60), loop_config());
    t.train(100);
    t.save_checkpoint(good);
  }
  Sac<float> agent(3, 1, small_config());
  Trainer<Pendulum> running(agent, Pendulum(60), Pendulum(60), loop_config());
  running.train(70);  // a different state from the file's
  const Snapshot before = Snapshot::of(running);
  const std::vector<char> bytes = read_bytes(good);
  ASSERT_GT(bytes.size(), 1000u);

  const std::string bad = temp_path("bad");
  std::vector<char> flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  write_bytes(bad, flipped);
  EXPECT_EQ(load_error(running, bad), CheckpointError::Kind::kCorrupt);
  expect_unchanged(before, Snapshot::of(running));

  write_bytes(bad, std::vector<char>(bytes.begin(), bytes.begin() + bytes.size() * 3 / 4));
  EXPECT_EQ(load_error(running, bad), CheckpointError::Kind::kTruncated);
  expect_unchanged(before, Snapshot::of(running));

  write_bytes(bad, {});
  EXPECT_EQ(load_error(running, bad), CheckpointError::Kind::kTruncated);
  EXPECT_EQ(load_error(running, temp_path("does_not_exist")), CheckpointError::Kind::kIo);
  expect_unchanged(before, Snapshot::of(running));

  // The intact file loads, and the trainer then continues from it.
  running.load_checkpoint(good);
  EXPECT_EQ(running.env_steps(), 100);
  running.train(110);
  std::remove(good.c_str());
  std::remove(bad.c_str());
}

TEST(AgentCheckpoint, AnotherConfigurationIsRefusedNamingTheField) {
  const std::string path = temp_path("config");
  {
    Sac<float> agent(3, 1, small_config());
    Trainer<Pendulum> t(agent, Pendulum(60), Pendulum(60), loop_config());
    t.train(60);
    t.save_checkpoint(path);
  }
  const auto refused = [&](const SacConfig& c, const std::string& field) {
    Sac<float> agent(3, 1, c);
    Trainer<Pendulum> t(agent, Pendulum(60), Pendulum(60), loop_config());
    t.train(45);
    const Snapshot before = Snapshot::of(t);
    std::string message;
    EXPECT_EQ(load_error(t, path, &message), CheckpointError::Kind::kLayout) << field;
    EXPECT_NE(message.find(field), std::string::npos) << message;
    expect_unchanged(before, Snapshot::of(t));
  };
  SacConfig c = small_config();
  c.critic.hidden = 32;
  refused(c, "critic.hidden");
  c = small_config();
  c.critic.arch = "simba";
  refused(c, "critic.arch");
  c = small_config();
  c.gamma = 0.9;
  refused(c, "gamma");
  c = small_config();
  c.replay_ratio = 1.0;
  refused(c, "replay_ratio");
  refused(small_config(2), "num_critics");

  // Other observation dimensions: refused by load_agent as well.
  Sac<float> wide(4, 1, small_config());
  try {
    load_agent(path, wide);
    ADD_FAILURE() << "accepted";
  } catch (const CheckpointError& e) {
    EXPECT_EQ(e.kind(), CheckpointError::Kind::kLayout);
    EXPECT_NE(std::string(e.what()).find("dimensions"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

TEST(AgentCheckpoint, AnotherEnvironmentIsRefusedAfterTheAgentSectionsValidated) {
  // Same agent configuration, but the file's environment has another time limit: the agent
  // sections come first and are valid, the environment section is refused, and nothing may have
  // been assigned.
  const std::string path = temp_path("env");
  {
    Sac<float> agent(3, 1, small_config());
    Trainer<Pendulum> t(agent, Pendulum(60), Pendulum(60), loop_config());
    t.train(80);
    t.save_checkpoint(path);
  }
  Sac<float> agent(3, 1, small_config());
  Trainer<Pendulum> t(agent, Pendulum(90), Pendulum(90), loop_config());
  t.train(50);
  const Snapshot before = Snapshot::of(t);
  std::string message;
  EXPECT_EQ(load_error(t, path, &message), CheckpointError::Kind::kLayout);
  EXPECT_NE(message.find("time limit"), std::string::npos) << message;
  expect_unchanged(before, Snapshot::of(t));
  std::remove(path.c_str());
}

}  // namespace
}  // namespace simba
