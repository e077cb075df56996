// Tests of include/simba/rl/env_registry.hpp (AnyEnv, make_env, presets) and
// include/simba/rl/envs/env_checkpoint.hpp (saving and restoring a running environment).
#include "simba/rl/env_registry.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/lqr_distractor.hpp"
#include "simba/rl/envs/pendulum.hpp"

namespace simba {
namespace env_registry_test {
namespace {

TEST(EnvRegistry, MakesEveryTaskByName) {
  struct Expected {
    const char* name;
    Index obs, act;
    int horizon;
  };
  const std::vector<Expected> all = {{"pendulum", 3, 1, 200},     {"mountaincar", 2, 1, 999},
                                     {"lqr64", 64, 4, 200},       {"lqr256", 256, 8, 200},
                                     {"pendulum16", 48, 16, 200}, {"reacher16", 52, 16, 200}};
  ASSERT_EQ(env_names().size(), all.size());
  for (const auto& e : all) {
    AnyEnv env = make_env(e.name);
    EXPECT_EQ(env.name(), e.name);
    EXPECT_EQ(env.observation_dim(), e.obs) << e.name;
    EXPECT_EQ(env.action_dim(), e.act) << e.name;
    EXPECT_EQ(env.max_episode_steps(), e.horizon) << e.name;
    EXPECT_TRUE(env.checkpointable()) << e.name;
    EXPECT_TRUE(is_env_name(e.name));
  }
}

TEST(EnvRegistry, UnknownNamesAreRefusedListingTheValidOnes) {
  EXPECT_FALSE(is_env_name("cartpole"));
  try {
    (void)make_env("cartpole");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("cartpole"), std::string::npos);
    EXPECT_NE(what.find("reacher16"), std::string::npos);
  }
}

TEST(EnvRegistry, AnyEnvStepsExactlyLikeTheWrappedTask) {
  AnyEnv any = make_env("pendulum");
  envs::Pendulum direct;
  Rng a(5), b(5);
  Eigen::VectorXd ox(3), oy(3);
  any.reset(a, ox);
  direct.reset(b, oy);
  EXPECT_EQ(ox, oy);
  ASSERT_NE(any.get<envs::Pendulum>(), nullptr);
  EXPECT_EQ(any.get<envs::MultiPendulum>(), nullptr);
  Eigen::VectorXd action(1);
  for (int t = 0; t < 200; ++t) {
    action[0] = std::sin(0.1 * t);
    const envs::StepResult x = any.step(action, ox);
    const envs::StepResult y = direct.step(action, oy);
    ASSERT_EQ(ox, oy) << t;
    ASSERT_EQ(x.reward, y.reward) << t;
    ASSERT_EQ(x.truncated, y.truncated) << t;
  }
  EXPECT_THROW(any.step(action, ox), std::logic_error) << "the episode has ended";
}

// Runs `name` into an episode, checkpoints it, restores into a fresh instance and checks that
// both continue identically to the end of the episode (noise engines included).
void check_round_trip(const std::string& name, int steps_before) {
  AnyEnv env = make_env(name);
  Rng rng(17);
  Eigen::VectorXd ox(env.observation_dim()), oy(env.observation_dim());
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
  const std::string path = ::testing::TempDir() + "env_registry_test_" + name;
  w.save(path);

  AnyEnv restored = make_env(name);
  Rng other(99);
  restored.reset(other, oy);  // a different episode, replaced by the load
  const CheckpointReader reader(path);
  SectionReader r = reader.section("env");
  const auto state = EnvCheckpoint<AnyEnv>::read(r, restored);
  r.expect_end();
  EnvCheckpoint<AnyEnv>::apply(restored, state);
  for (int t = steps_before; t < env.max_episode_steps(); ++t) {
    fill_uniform(a, actions, -1.0, 1.0);
    const envs::StepResult x = env.step(a, ox);
    const envs::StepResult y = restored.step(a, oy);
    ASSERT_EQ(ox, oy) << name << " step " << t;
    ASSERT_EQ(x.reward, y.reward) << name << " step " << t;
    ASSERT_EQ(x.terminated, y.terminated) << name << " step " << t;
    ASSERT_EQ(x.truncated, y.truncated) << name << " step " << t;
    if (x.terminated) break;
  }
  std::remove(path.c_str());
}

TEST(EnvCheckpoint, EveryTaskContinuesBitIdenticallyAfterARestore) {
  for (const auto& name : env_names()) check_round_trip(name, 37);
  check_round_trip("pendulum", 0);
}

TEST(EnvCheckpoint, RefusesAnotherTaskOrShape) {
  const auto saved = [](const std::string& name) {
    AnyEnv env = make_env(name);
    Rng rng(1);
    Eigen::VectorXd obs;
    env.reset(rng, obs);
    CheckpointWriter w;
    w.begin_section("env");
    EnvCheckpoint<AnyEnv>::write(w, env);
    const std::string path = ::testing::TempDir() + "env_registry_test_refuse_" + name;
    w.save(path);
    return path;
  };
  const auto refused = [](const std::string& path, AnyEnv target, const std::string& needle) {
    const CheckpointReader reader(path);
    SectionReader r = reader.section("env");
    try {
      (void)EnvCheckpoint<AnyEnv>::read(r, target);
      ADD_FAILURE() << "accepted";
    } catch (const CheckpointError& e) {
      EXPECT_EQ(e.kind(), CheckpointError::Kind::kLayout);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string lqr = saved("lqr64");
  refused(lqr, make_env("lqr256"), "lqr64");                                  // by name
  refused(lqr, AnyEnv("lqr64", envs::LqrDistractor(8, 240)), "integrators");  // by shape
  refused(saved("pendulum"), AnyEnv("pendulum", envs::Pendulum(100)), "time limit");
  std::remove(lqr.c_str());
}

// The task facts are forwarded (they choose the agent's defaults).
TEST(EnvRegistry, AnyEnvTellsWhetherTheWrappedTaskCanTerminate) {
  for (const auto& name : env_names())
    EXPECT_EQ(make_env(name).can_terminate(), name == "mountaincar") << name;
}

// A copy is an independent value (Trainer restores a refused step from one); assigning a copy of
// the same task back restores the state exactly.
TEST(EnvRegistry, AnyEnvCopiesAreDeepAndAssignmentRestoresTheState) {
  AnyEnv env = make_env("lqr64");
  Rng rng(3);
  Eigen::VectorXd obs(env.observation_dim());
  env.reset(rng, obs);
  Eigen::VectorXd action = Eigen::VectorXd::Constant(env.action_dim(), 0.5);
  for (int t = 0; t < 5; ++t) env.step(action, obs);
  const AnyEnv saved = env;
  const envs::StepResult first = env.step(action, obs);
  const Eigen::VectorXd obs_after = obs;
  const double reward_after = first.reward;
  env.step(action, obs);
  ASSERT_NE(env.get<envs::LqrDistractor>()->elapsed_steps(),
            saved.get<envs::LqrDistractor>()->elapsed_steps());
  const envs::LqrDistractor* before_assign = env.get<envs::LqrDistractor>();
  env = saved;
  EXPECT_EQ(env.get<envs::LqrDistractor>(), before_assign) << "same type: assigned in place";
  const envs::StepResult again = env.step(action, obs);
  EXPECT_EQ(obs, obs_after);
  EXPECT_EQ(again.reward, reward_after);
  env = make_env("pendulum");  // another type: replaced
  EXPECT_NE(env.get<envs::Pendulum>(), nullptr);
  EXPECT_EQ(env.name(), "pendulum");
}

}  // namespace
}  // namespace env_registry_test
}  // namespace simba
