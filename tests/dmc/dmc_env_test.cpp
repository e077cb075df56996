// What every DMC task shares (dmc_env.hpp, model.hpp, physics.hpp, registry.hpp): the environment
// concept, action repeat, refusals, finding the model files, copies as independent values,
// checkpoints and a trainer that resumes mid-episode.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "dmc_support.hpp"
#include "simba/core/checkpoint.hpp"
#include "simba/dmc/registry.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/trainer.hpp"

namespace {

using namespace simba;
using namespace simba::dmc;
namespace fs = std::filesystem;

static_assert(envs::check_environment<CheetahRun>());
static_assert(envs::check_environment<WalkerWalk>());
static_assert(std::is_copy_constructible_v<WalkerWalk> && std::is_copy_assignable_v<WalkerWalk>);
static_assert(has_env_checkpoint_v<CheetahRun>);

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A directory holding a copy of pendulum.xml with the hinge damping changed to 0.5.
std::string modified_model_dir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / name;
  fs::create_directories(dir);
  std::string xml = slurp(find_model_file("pendulum.xml"));
  const std::string from = "damping=\"0.1\"";
  const auto at = xml.find(from);
  EXPECT_NE(at, std::string::npos);
  xml.replace(at, from.size(), "damping=\"0.5\"");
  std::ofstream(dir / "pendulum.xml") << xml;
  return dir.string();
}

TEST(DmcEnv, RepeatsEachActionTwiceAndSumsTheRewards) {
  CartpoleSwingup twice;                    // the default: action repeat 2
  CartpoleSwingup once(DmcOptions{1, {}});  // the plain dm_control task
  Rng r1(7), r2(7);
  EXPECT_EQ(twice.reset(r1), once.reset(r2));
  Rng actions(1);
  Eigen::VectorXd u(1);
  for (int t = 0; t < 100; ++t) {
    u[0] = uniform(actions, -1.0, 1.0);
    const double a = once.step(u).reward;
    const double b = once.step(u).reward;
    const envs::StepResult x = twice.step(u);
    ASSERT_EQ(x.reward, a + b) << t;
    ASSERT_EQ(twice.observation(), once.observation()) << t;
  }
  EXPECT_EQ(twice.elapsed_steps(), 100);
  EXPECT_EQ(twice.env_steps(), 200);
  EXPECT_EQ(once.max_episode_steps(), 1000);
  // An odd repeat: the last agent step stops at the 1000-step limit.
  CartpoleSwingup thrice(DmcOptions{3, {}});
  EXPECT_EQ(thrice.max_episode_steps(), 334);
  Rng r3(1);
  thrice.reset(r3);
  for (int t = 0; t < 334; ++t) thrice.step(Eigen::VectorXd::Zero(1));
  EXPECT_EQ(thrice.env_steps(), 1000);
  EXPECT_THROW(CartpoleSwingup(DmcOptions{0, {}}), std::invalid_argument);
}

TEST(DmcEnv, RefusesBadActionsAndStepsOutsideAnEpisode) {
  CheetahRun env;
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(6)), std::logic_error);  // before reset
  Rng rng(1);
  env.reset(rng);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(5)), std::invalid_argument);
  Eigen::VectorXd nan = Eigen::VectorXd::Zero(6);
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(env.step(nan), std::domain_error);
  nan[3] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(env.step(nan), std::domain_error);
  EXPECT_NO_THROW(env.step(Eigen::VectorXd::Zero(6)));  // the refusals left the episode running
}

TEST(DmcModel, AMissingFileNamesEveryPathTried) {
  try {
    find_model_file("no_such_task.xml", "/nonexistent/dir");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/nonexistent/dir/no_such_task.xml"), std::string::npos) << what;
    EXPECT_NE(what.find(std::string(SIMBA_DMC_MODEL_DIR) + "/no_such_task.xml"), std::string::npos)
        << what;
  }
  EXPECT_THROW(load_model("no_such_task.xml"), std::runtime_error);
}

TEST(DmcModel, AFileMuJoCoRefusesNamesThePathAndTheReason) {
  const fs::path dir = fs::path(::testing::TempDir()) / "dmc_bad_model";
  fs::create_directories(dir);
  std::ofstream(dir / "pendulum.xml") << "<mujoco><worldbody><body><joint range=\"0 1\"/>"
                                         "<geom size=\"1\"/></body></worldbody></mujoco>";
  try {
    PendulumSwingup env(DmcOptions{2, dir.string()});
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find((dir / "pendulum.xml").string()), std::string::npos) << what;
    EXPECT_NE(what.find("MuJoCo"), std::string::npos) << what;
  }
}

TEST(DmcModel, TheConstructorArgumentAndTheEnvironmentVariableOverrideTheBuiltInDirectory) {
  EXPECT_EQ(PendulumSwingup().model()->dof_damping[0], 0.1);  // the source tree's file
  const std::string dir = modified_model_dir("dmc_model_override");
  EXPECT_EQ(PendulumSwingup(DmcOptions{2, dir}).model()->dof_damping[0], 0.5);
  ASSERT_EQ(setenv("SIMBA_DMC_MODEL_DIR", dir.c_str(), 1), 0);
  EXPECT_EQ(PendulumSwingup().model()->dof_damping[0], 0.5);
  // The argument comes first, the variable second: a directory without the file falls through.
  EXPECT_EQ(PendulumSwingup(DmcOptions{2, "/nonexistent"}).model()->dof_damping[0], 0.5);
  unsetenv("SIMBA_DMC_MODEL_DIR");
  EXPECT_EQ(PendulumSwingup().model()->dof_damping[0], 0.1);
}

TEST(DmcEnv, ACopyIsAnIndependentValue) {
  WalkerWalk a;
  Rng rng(3);
  a.reset(rng);
  Rng actions(4);
  Eigen::VectorXd u(6);
  for (int t = 0; t < 20; ++t) {
    fill_uniform(u, actions, -1.0, 1.0);
    a.step(u);
  }
  WalkerWalk b = a;
  EXPECT_EQ(b.model(), a.model());  // shared, read-only
  EXPECT_NE(b.data(), a.data());    // its own simulation state
  const Eigen::VectorXd saved = b.observation();
  const double saved_time = b.data()->time;
  for (int t = 0; t < 10; ++t) a.step(Eigen::VectorXd::Ones(6));
  EXPECT_EQ(b.observation(), saved);  // untouched by a's steps
  EXPECT_EQ(b.data()->time, saved_time);
  // Copy-assignment between copies of one model reuses the state's memory.
  const mjData* b_data = b.data();
  b = a;
  EXPECT_EQ(b.data(), b_data);
  EXPECT_EQ(b.observation(), a.observation());
  for (int t = 0; t < 30; ++t) {
    fill_uniform(u, actions, -1.0, 1.0);
    const envs::StepResult x = a.step(u);
    const envs::StepResult y = b.step(u);
    ASSERT_EQ(a.observation(), b.observation()) << t;
    ASSERT_EQ(x.reward, y.reward) << t;
  }
}

// Runs `task` for `steps_before` agent steps, checkpoints it, restores into a fresh environment
// (reset to another episode first) and checks that both continue identically to the end.
void check_round_trip(const std::string& task, int steps_before) {
  AnyEnv env = dmc::make_env(task);
  Rng rng(17);
  Eigen::VectorXd ox, oy;  // the observations, owned here (the concept's two-argument forms)
  env.reset(rng, ox);
  Rng actions(3);
  Eigen::VectorXd a(env.action_dim());
  for (int t = 0; t < steps_before; ++t) {
    fill_uniform(a, actions, -1.0, 1.0);
    env.step(a, ox);
  }
  CheckpointWriter w;
  w.begin_section("env");
  EnvCheckpoint<AnyEnv>::write(w, env);
  const std::string path = ::testing::TempDir() + "dmc_env_test_" + task;
  w.save(path);

  AnyEnv restored = dmc::make_env(task);
  Rng other(99);
  restored.reset(other, oy);
  const CheckpointReader reader(path);
  SectionReader r = reader.section("env");
  const auto state = EnvCheckpoint<AnyEnv>::read(r, restored);
  r.expect_end();
  EnvCheckpoint<AnyEnv>::apply(restored, state);
  for (int t = steps_before; t < env.max_episode_steps(); ++t) {
    fill_uniform(a, actions, -1.0, 1.0);
    const envs::StepResult x = env.step(a, ox);
    const envs::StepResult y = restored.step(a, oy);
    ASSERT_EQ(ox, oy) << task << " step " << t;
    ASSERT_EQ(x.reward, y.reward) << task << " step " << t;
    ASSERT_EQ(x.truncated, y.truncated) << task << " step " << t;
  }
  std::remove(path.c_str());
}

TEST(DmcEnv, ACheckpointContinuesTheEpisodeBitForBit) {
  for (const std::string& task : dmc::task_names()) check_round_trip(task, 137);
  check_round_trip("walker-walk", 0);
}

TEST(DmcEnv, ACheckpointOfAnotherTaskOrRepeatIsRefused) {
  CheckpointWriter w;
  w.begin_section("env");
  AnyEnv cheetah = dmc::make_env("cheetah-run");
  Rng rng(1);
  Eigen::VectorXd observation;
  cheetah.reset(rng, observation);
  EnvCheckpoint<AnyEnv>::write(w, cheetah);
  const std::string path = ::testing::TempDir() + "dmc_env_test_refused";
  w.save(path);
  const CheckpointReader reader(path);
  {
    SectionReader r = reader.section("env");
    AnyEnv walker = dmc::make_env("walker-walk");
    EXPECT_THROW(EnvCheckpoint<AnyEnv>::read(r, walker), CheckpointError);
  }
  {
    SectionReader r = reader.section("env");
    AnyEnv once = dmc::make_env("cheetah-run", DmcOptions{1, {}});
    EXPECT_THROW(EnvCheckpoint<AnyEnv>::read(r, once), CheckpointError);
  }
  std::remove(path.c_str());
}

TEST(DmcRegistry, NamesAndRefusals) {
  for (const std::string& task : dmc::task_names()) {
    const AnyEnv env = dmc::make_env(task);
    EXPECT_EQ(env.name(), "dmc:" + task);
    EXPECT_TRUE(env.checkpointable());
    EXPECT_EQ(env.max_episode_steps(), 500);
    EXPECT_EQ(dmc::make_env("dmc:" + task).name(), env.name());
  }
  // The document's summary table: observation and action sizes.
  const std::pair<const char*, std::pair<int, int>> sizes[] = {
      {"cartpole-swingup", {5, 1}}, {"pendulum-swingup", {3, 1}}, {"cheetah-run", {17, 6}},
      {"walker-walk", {24, 6}},     {"reacher-easy", {6, 2}},     {"reacher-hard", {6, 2}},
      {"hopper-stand", {15, 4}},    {"hopper-hop", {15, 4}},      {"finger-spin", {9, 2}}};
  EXPECT_EQ(dmc::task_names().size(), 9u);
  for (const auto& [task, dims] : sizes) {
    const AnyEnv env = dmc::make_env(task);
    EXPECT_EQ(env.observation_dim(), dims.first) << task;
    EXPECT_EQ(env.action_dim(), dims.second) << task;
  }
  try {
    dmc::make_env("humanoid-run");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cheetah-run"), std::string::npos) << e.what();
  }
}

TEST(DmcTrainer, AResumedTrainerContinuesTheSameEpisode) {
  SacConfig c;
  c.actor = {"simba", 8, 1};
  c.critic = {"mlp", 16, 1};
  c.batch_size = 16;
  c.buffer_capacity = 1000;
  c.warmup_steps = 40;
  c.replay_ratio = 0.5;
  c.seed = 5;
  TrainerConfig tc;
  tc.eval_every = 0;
  tc.eval_at_start = false;
  const CheetahRun probe;
  Sac<float> agent(probe, c);
  EXPECT_NEAR(*agent.config().gamma, 0.99, 1e-12);  // 500 agent steps: the paper's 0.99
  Trainer<CheetahRun> first(agent, CheetahRun(), CheetahRun(), tc);
  first.train(90);  // mid-episode (500 agent steps)
  std::stringstream io;
  first.save_checkpoint(io);

  Sac<float> other_agent(probe, c);
  Trainer<CheetahRun> resumed(other_agent, CheetahRun(), CheetahRun(), tc);
  resumed.load_checkpoint(io);
  EXPECT_EQ(resumed.train_env().elapsed_steps(), 90);
  EXPECT_EQ(resumed.train_env().observation(), first.train_env().observation());
  first.train(600);  // past the end of the first episode, into the second
  resumed.train(600);
  EXPECT_EQ(resumed.train_env().observation(), first.train_env().observation());
  EXPECT_EQ(resumed.train_env().elapsed_steps(), 100);
  EXPECT_EQ(other_agent.actor().params().values(), agent.actor().params().values());
}

}  // namespace
