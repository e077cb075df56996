// Tests of whole-agent and whole-training checkpoints (include/simba/rl/agent_checkpoint.hpp,
// replay_checkpoint.hpp and Trainer::save_checkpoint / load_checkpoint): exact resume, refusal of
// other configurations, environments and damaged files, with the running objects left untouched.
#include "simba/rl/agent_checkpoint.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/rl/envs/lqr_distractor.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/trainer.hpp"

namespace simba {
namespace agent_checkpoint_test {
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

// Architecture fields (the networks, the critic count) must match; training fields may differ.
TEST(AgentCheckpoint, AnotherArchitectureIsRefusedNamingTheField) {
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

// A checkpoint was refused when only a training setting differed (batch size, seed, discount,
// replay ratio): it now loads, with the agent's own settings, and config_differences() lists what
// differed; the loaded state is the file's.
TEST(AgentCheckpoint, AnotherTrainingSettingLoadsAndIsReported) {
  const std::string path = temp_path("training_setting");
  std::uint32_t saved_checksum = 0;
  {
    Sac<float> agent(3, 1, small_config());
    Trainer<Pendulum> t(agent, Pendulum(60), Pendulum(60), loop_config());
    t.train(60);
    t.save_checkpoint(path);
    saved_checksum = parameter_checksum(agent);
  }
  SacConfig c = small_config();
  c.batch_size *= 2;
  c.seed += 1;
  c.gamma = 0.9;
  c.replay_ratio = 1.0;
  c.critic_lr *= 3;
  Sac<float> agent(3, 1, c);
  Trainer<Pendulum> t(agent, Pendulum(60), Pendulum(60), loop_config());
  ASSERT_NO_THROW(t.load_checkpoint(path));
  EXPECT_EQ(parameter_checksum(agent), saved_checksum);
  EXPECT_EQ(t.env_steps(), 60);
  EXPECT_EQ(agent.config().batch_size, c.batch_size) << "the agent keeps its own settings";
  const CheckpointReader reader(path);
  std::vector<std::string> keys;
  for (const ConfigDifference& d :
       config_differences<SacConfig>(reader, "sac.config", sac_config_fields(c))) {
    keys.push_back(d.key);
    EXPECT_NE(d.in_file, d.in_agent) << d.key;
  }
  EXPECT_EQ(keys,
            (std::vector<std::string>{"critic_lr", "gamma", "batch_size", "replay_ratio", "seed"}));
  EXPECT_TRUE(config_differences<SacConfig>(reader, "sac.config", sac_config_fields(small_config()))
                  .empty());
  EXPECT_TRUE(is_training_field<SacConfig>("batch_size") &&
              !is_training_field<SacConfig>("critic.hidden") &&
              !is_training_field<SacConfig>("num_critics") &&
              !is_training_field<SacConfig>("a_field_nobody_knows"));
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

// ---- Field-by-field validation (issue 9) ------------------------------------------------------

// The agent's image in memory: equal images mean bit-identical agents.
std::vector<unsigned char> agent_image(const Sac<float>& agent) {
  CheckpointWriter w;
  write_sac(w, agent);
  return w.bytes();
}

// A trainer checkpoint written through the same descriptions as Trainer::write, with the agent's
// and the loop's state edited first: the file is intact (valid checksums), only its values differ.
template <typename Env>
std::vector<unsigned char> edited_checkpoint(
    const Trainer<Env>& t, const std::function<void(SacCheckpointState<float>&)>& edit_agent,
    const std::function<void(TrainerLoopState&)>& edit_loop) {
  CheckpointWriter w;
  SacCheckpointState<float> s = sac_state(t.agent());
  if (edit_agent) edit_agent(s);
  // Counts unchecked: the edits write values that a save refuses (and a load must refuse).
  write_staged_agent<float>(w, t.agent(), "sac.", sac_config_fields(t.agent().config()), s,
                            /*check_counts=*/false);
  TrainerLoopState loop = t.loop_state();
  if (edit_loop) edit_loop(loop);
  CheckpointOutArchive loop_out(w, "", /*check_counts=*/false);
  describe(loop_out, loop, t.state_shape());
  w.begin_section("trainer.env");
  EnvCheckpoint<Env>::write(w, const_cast<Trainer<Env>&>(t).train_env());
  write_replay_buffer(w, "trainer.replay", t.buffer());
  return w.bytes();
}

TEST(AgentCheckpoint, OutOfBoundsValuesInAnIntactFileAreRefusedAndChangeNothing) {
  Sac<float> source_agent(3, 1, small_config(2));
  Trainer<Pendulum> source(source_agent, Pendulum(60), Pendulum(60), loop_config());
  source.train(100);

  Sac<float> agent(3, 1, small_config(2));
  Trainer<Pendulum> running(agent, Pendulum(60), Pendulum(60), loop_config());
  running.train(70);
  const Snapshot before = Snapshot::of(running);
  const std::vector<unsigned char> agent_before = agent_image(agent);

  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  Rng zero_engine;
  set_rng_state(zero_engine, [] {
    std::string s;
    for (std::size_t i = 0; i < Rng::state_size; ++i) s += "0 ";
    return s + std::to_string(Rng::state_size);
  }());
  using AgentEdit = std::function<void(SacCheckpointState<float>&)>;
  using LoopEdit = std::function<void(TrainerLoopState&)>;
  const AgentEdit no_agent_edit;  // empty: no edit
  const LoopEdit no_loop_edit;
  struct Case {
    const char* what;
    AgentEdit agent;
    LoopEdit loop;
  };
  const std::vector<Case> cases = {
      {"AdamW step INT64_MAX", [&](auto& s) { s.actor_opt.step = kMax; }, no_loop_edit},
      {"AdamW step 2^53 + 1", [&](auto& s) { s.critic_opts[1].step = kMaxCheckpointCount + 1; },
       no_loop_edit},
      {"SAC update count INT64_MAX", [&](auto& s) { s.updates = kMax; }, no_loop_edit},
      {"negative SAC update count", [&](auto& s) { s.updates = -1; }, no_loop_edit},
      {"NaN actor parameter", [&](auto& s) { s.actor[3] = nan; }, no_loop_edit},
      {"infinite target parameter", [&](auto& s) { s.targets[1][0] = -inf; }, no_loop_edit},
      {"NaN temperature", [&](auto& s) { s.temperature[0] = nan; }, no_loop_edit},
      {"infinite temperature", [&](auto& s) { s.temperature[0] = inf; }, no_loop_edit},
      {"log_alpha whose exp overflows", [&](auto& s) { s.temperature[0] = 1000.0f; }, no_loop_edit},
      {"all-zero agent engine", [&](auto& s) { s.rng = zero_engine; }, no_loop_edit},
      {"trainer env steps INT64_MAX", no_agent_edit, [&](auto& l) { l.env_steps = kMax; }},
      {"report window count INT64_MAX", no_agent_edit, [&](auto& l) { l.window.count = kMax; }},
      {"negative window count", no_agent_edit, [&](auto& l) { l.window.count = -1; }},
      {"NaN window sum", no_agent_edit,
       [&](auto& l) { l.window.critic_loss = std::numeric_limits<double>::quiet_NaN(); }},
      {"infinite episode return", no_agent_edit,
       [&](auto& l) { l.episode_return = std::numeric_limits<double>::infinity(); }},
      {"all-zero reset engine", no_agent_edit, [&](auto& l) { l.env_rng = zero_engine; }},
      {"report updates INT64_MAX", no_agent_edit, [&](auto& l) { l.last_report.updates = kMax; }},
  };
  // The unedited image loads: each refusal below is due to its one edit.
  {
    Sac<float> a(3, 1, small_config(2));
    Trainer<Pendulum> t(a, Pendulum(60), Pendulum(60), loop_config());
    t.load(CheckpointReader::from_memory(edited_checkpoint(source, no_agent_edit, no_loop_edit)));
    EXPECT_EQ(t.env_steps(), 100);
    EXPECT_EQ(agent_image(a), agent_image(source_agent));
  }
  for (const Case& c : cases) {
    const auto image = edited_checkpoint(source, c.agent, c.loop);
    try {
      running.load(CheckpointReader::from_memory(image));
      ADD_FAILURE() << c.what << ": accepted";
    } catch (const CheckpointError& e) {
      EXPECT_EQ(e.kind(), CheckpointError::Kind::kLayout) << c.what << ": " << e.what();
    }
    expect_unchanged(before, Snapshot::of(running));
    EXPECT_EQ(agent_image(agent), agent_before) << c.what;
    // load_agent validates the agent's sections alone with the same checks.
    if (!c.loop) {
      Sac<float>& target = running.agent();
      EXPECT_THROW(apply_sac(target, read_sac(CheckpointReader::from_memory(image), target)),
                   CheckpointError)
          << c.what;
      EXPECT_EQ(agent_image(agent), agent_before) << c.what;
    }
  }
}

// ---- One description per type (issue 10 item 5) ----------------------------------------------

// A dynamic vector of the given entries (no fixed-size temporaries: GCC 12 misreports their
// AVX-512 copies as out of bounds).
Eigen::VectorXd vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Index>(values.size()));
  Index i = 0;
  for (const double x : values) v[i++] = x;
  return v;
}

TEST(AgentCheckpoint, EveryTrainerLoopFieldSurvivesARoundTrip) {
  const TrainerStateShape shape{3, 2, 50};
  TrainerLoopState s;
  s.env_steps = 1001;
  s.episodes = 17;
  s.accumulator = 0.625;
  s.rng.seed(5);
  s.rng.discard(3);
  s.env_rng.seed(6);
  s.obs = vec({0.5, -1.5, 2.25});
  s.episode_return = -12.75;
  s.episode_length = 49;
  s.wall_seconds = 33.5;
  s.started = true;
  s.window = {7, 1.5, -2.5, 0.125, 3.5, 4.75};
  s.has_report = true;
  s.last_report.env_step = 1000;
  s.last_report.updates = 990;
  s.last_report.wall_seconds = 30.25;
  s.last_report.eval_return_mean = -150.5;
  s.last_report.eval_return_std = 8.5;
  s.last_report.critic_loss = std::numeric_limits<double>::quiet_NaN();  // allowed: no updates
  s.last_report.actor_loss = 2.5;
  s.last_report.alpha = 0.03125;
  s.last_report.entropy = -1.25;
  s.last_report.q_mean = 20.5;
  s.last_report.env_steps_per_s = 1234.5;
  s.last_report.updates_per_s = 617.25;
  s.action = vec({0.25, -0.75});

  CheckpointWriter w;
  CheckpointOutArchive out(w);
  TrainerLoopState written = s;
  describe(out, written, shape);
  const CheckpointReader reader = CheckpointReader::from_memory(w.bytes());
  CheckpointInArchive in(reader);
  TrainerLoopState r;
  describe(in, r, shape);
  in.finish();

  const TrainerLoopState defaults;
  EXPECT_EQ(r.env_steps, s.env_steps);
  EXPECT_EQ(r.episodes, s.episodes);
  EXPECT_EQ(r.accumulator, s.accumulator);
  EXPECT_EQ(r.rng, s.rng);
  EXPECT_NE(r.rng, defaults.rng);
  EXPECT_EQ(r.env_rng, s.env_rng);
  EXPECT_NE(r.env_rng, r.rng);
  EXPECT_EQ(r.obs, s.obs);
  EXPECT_EQ(r.episode_return, s.episode_return);
  EXPECT_EQ(r.episode_length, s.episode_length);
  EXPECT_EQ(r.wall_seconds, s.wall_seconds);
  EXPECT_EQ(r.started, s.started);
  EXPECT_EQ(r.window.count, s.window.count);
  EXPECT_EQ(r.window.critic_loss, s.window.critic_loss);
  EXPECT_EQ(r.window.actor_loss, s.window.actor_loss);
  EXPECT_EQ(r.window.alpha, s.window.alpha);
  EXPECT_EQ(r.window.entropy, s.window.entropy);
  EXPECT_EQ(r.window.q_mean, s.window.q_mean);
  EXPECT_EQ(r.has_report, s.has_report);
  EXPECT_EQ(r.last_report.env_step, s.last_report.env_step);
  EXPECT_EQ(r.last_report.updates, s.last_report.updates);
  EXPECT_EQ(r.last_report.wall_seconds, s.last_report.wall_seconds);
  EXPECT_EQ(r.last_report.eval_return_mean, s.last_report.eval_return_mean);
  EXPECT_EQ(r.last_report.eval_return_std, s.last_report.eval_return_std);
  EXPECT_TRUE(std::isnan(r.last_report.critic_loss));
  EXPECT_EQ(r.last_report.actor_loss, s.last_report.actor_loss);
  EXPECT_EQ(r.last_report.alpha, s.last_report.alpha);
  EXPECT_EQ(r.last_report.entropy, s.last_report.entropy);
  EXPECT_EQ(r.last_report.q_mean, s.last_report.q_mean);
  EXPECT_EQ(r.last_report.env_steps_per_s, s.last_report.env_steps_per_s);
  EXPECT_EQ(r.last_report.updates_per_s, s.last_report.updates_per_s);
  EXPECT_EQ(r.action, s.action);
}

// Issue 23 item 9: the bound on a saved counter is the same when saving as when loading. A count
// of exactly kMaxCheckpointCount (2^53) is written and read back; one beyond it (or a negative
// one) is refused by the save, naming the section and the field, as the load would refuse it,
// instead of being written into a file that cannot be loaded.
TEST(AgentCheckpoint, CountBoundsAreTheSameWhenSavingAsWhenLoading) {
  const auto round_trip = [](std::int64_t value) {
    CheckpointWriter w;
    CheckpointOutArchive out(w, "x.");
    std::int64_t written = value;
    out.section("counts");
    out.count("update count", written);
    const CheckpointReader reader = CheckpointReader::from_memory(w.bytes());
    CheckpointInArchive in(reader, "x.");
    std::int64_t read = -7;
    in.section("counts");
    in.count("update count", read);
    in.finish();
    return read;
  };
  EXPECT_EQ(round_trip(0), 0);
  EXPECT_EQ(round_trip(kMaxCheckpointCount), kMaxCheckpointCount);
  const std::string bound = std::to_string(kMaxCheckpointCount);
  for (const std::int64_t bad :
       {kMaxCheckpointCount + 1, std::int64_t{-1}, std::numeric_limits<std::int64_t>::max()}) {
    try {
      round_trip(bad);
      ADD_FAILURE() << "a count of " << bad << " was saved";
    } catch (const CheckpointError& e) {
      EXPECT_EQ(e.kind(), CheckpointError::Kind::kLayout);
      EXPECT_EQ(std::string(e.what()),
                "checkpoint '': layout mismatch: section 'x.counts': cannot save update count " +
                    std::to_string(bad) + ", outside [0, " + bound +
                    "]: a checkpoint with it would not load");
    }
  }
  // A smaller bound given to count() (e.g. the episode length) is the same on both sides too.
  CheckpointWriter w;
  CheckpointOutArchive out(w);
  out.section("s");
  int length = 5;
  EXPECT_NO_THROW(out.count("episode_length", length, 5));
  length = 6;
  EXPECT_THROW(out.count("episode_length", length, 5), CheckpointError);
  // The trainer's loop state: env steps at the bound save; beyond it the save is refused.
  TrainerLoopState s;
  s.obs = Eigen::VectorXd::Zero(2);
  s.action = Eigen::VectorXd::Zero(1);
  s.env_steps = kMaxCheckpointCount;
  const TrainerStateShape shape{2, 1, 10, false};
  CheckpointWriter ok;
  CheckpointOutArchive ok_out(ok);
  EXPECT_NO_THROW(describe(ok_out, s, shape));
  s.env_steps = kMaxCheckpointCount + 1;
  CheckpointWriter refused;
  CheckpointOutArchive refused_out(refused);
  try {
    describe(refused_out, s, shape);
    ADD_FAILURE() << "env_steps beyond the bound was saved";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("section 'trainer.state': cannot save env_steps"),
              std::string::npos)
        << e.what();
  }
}

TEST(AgentCheckpoint, EveryAgentStateFieldSurvivesARoundTrip) {
  Sac<float> agent(3, 1, small_config(2));
  // Distinct values in every vector, so that a swapped or dropped field shows.
  SacCheckpointState<float> s = sac_state(agent);
  float next = 0.001f;
  const auto fill = [&](Vector<float>& v) {
    for (Index i = 0; i < v.size(); ++i) v[i] = (next += 0.001f);
  };
  const auto fill_opt = [&](AdamWState<float>& o, std::int64_t step) {
    fill(o.exp_avg);
    fill(o.exp_avg_sq);
    o.step = step;
  };
  fill(s.actor);
  fill(s.temperature);
  fill_opt(s.actor_opt, 11);
  fill_opt(s.temperature_opt, 12);
  for (std::size_t i = 0; i < 2; ++i) {
    fill(s.critics[i]);
    fill(s.targets[i]);
    fill_opt(s.critic_opts[i], 13 + static_cast<std::int64_t>(i));
  }
  s.rsnorm.mean = vec({0.5, 1.5, 2.5});
  s.rsnorm.var = vec({3.5, 4.5, 5.5});
  s.rsnorm.count = 42;
  s.rng.seed(99);
  s.updates = 1234;

  CheckpointWriter w;
  CheckpointOutArchive out(w, "sac.");
  SacCheckpointState<float> written = s;
  describe(out, written, agent);
  const CheckpointReader reader = CheckpointReader::from_memory(w.bytes());
  CheckpointInArchive in(reader, "sac.");
  SacCheckpointState<float> r;
  describe(in, r, agent);
  in.finish();

  EXPECT_EQ(r.actor, s.actor);
  EXPECT_EQ(r.temperature, s.temperature);
  const auto same_opt = [](const AdamWState<float>& a, const AdamWState<float>& b) {
    return a.exp_avg == b.exp_avg && a.exp_avg_sq == b.exp_avg_sq && a.step == b.step;
  };
  EXPECT_TRUE(same_opt(r.actor_opt, s.actor_opt));
  EXPECT_TRUE(same_opt(r.temperature_opt, s.temperature_opt));
  ASSERT_EQ(r.critics.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(r.critics[i], s.critics[i]) << i;
    EXPECT_EQ(r.targets[i], s.targets[i]) << i;
    EXPECT_TRUE(same_opt(r.critic_opts[i], s.critic_opts[i])) << i;
  }
  EXPECT_EQ(r.rsnorm.mean, s.rsnorm.mean);
  EXPECT_EQ(r.rsnorm.var, s.rsnorm.var);
  EXPECT_EQ(r.rsnorm.count, s.rsnorm.count);
  EXPECT_EQ(r.rng, s.rng);
  EXPECT_EQ(r.updates, s.updates);

  // Applied to an agent, the state is what sac_state() reads back.
  apply_sac(agent, r);
  const SacCheckpointState<float> applied = sac_state(agent);
  EXPECT_EQ(applied.actor, s.actor);
  EXPECT_EQ(applied.critics[1], s.critics[1]);
  EXPECT_EQ(applied.updates, s.updates);
}

// ---- Streams and memory (issue 10 item 5) -----------------------------------------------------

TEST(AgentCheckpoint, TrainerAndAgentRoundTripThroughAStreamInsideOtherData) {
  Sac<float> agent(3, 1, small_config());
  Trainer<Pendulum> t(agent, Pendulum(60), Pendulum(60), loop_config());
  t.train(90);
  std::stringstream io;
  io << "user header\n";
  t.save_checkpoint(io);
  io << "between";
  save_agent(io, agent);
  io << "user trailer";

  Sac<float> other_agent(3, 1, small_config());
  Trainer<Pendulum> other(other_agent, Pendulum(60), Pendulum(60), loop_config());
  std::string line;
  std::getline(io, line);
  ASSERT_EQ(line, "user header");
  other.load_checkpoint(io);
  char between[7];
  io.read(between, 7);
  ASSERT_EQ(std::string(between, 7), "between");
  Sac<float> agent_only(3, 1, small_config());
  load_agent(io, agent_only);
  std::string rest((std::istreambuf_iterator<char>(io)), std::istreambuf_iterator<char>());
  EXPECT_EQ(rest, "user trailer");
  EXPECT_EQ(other.env_steps(), 90);
  EXPECT_EQ(agent_image(other_agent), agent_image(agent));
  EXPECT_EQ(agent_image(agent_only), agent_image(agent));
  other.train(120);
  t.train(120);
  expect_same_training_state(t, other);
}

}  // namespace
}  // namespace agent_checkpoint_test
}  // namespace simba
