// Tests of examples/presets.hpp, the training presets of the toy tasks used by simba_sac.
#include <gtest/gtest.h>

#include <optional>
#include <stdexcept>
#include <string>

#include "../../examples/presets.hpp"

namespace simba_examples {
namespace examples_presets_test {
namespace {

using simba::AnyEnv;
using simba::discount_heuristic;
using simba::env_names;
using simba::make_env;
using simba::validate;

TEST(EnvPreset, UnknownNamesAreRefused) {
  EXPECT_THROW((void)env_preset("cartpole"), std::invalid_argument);
}

// Every field resolved: the presets are complete configurations for Sac(obs_dim, act_dim, c).
TEST(EnvPreset, EveryPresetIsAValidConfigurationWithTheHeuristicDiscount) {
  for (const auto& name : env_names()) {
    for (const bool paper : {false, true}) {
      const EnvPreset p = env_preset(name, paper);
      EXPECT_NO_THROW(validate(p.sac)) << name;
      ASSERT_TRUE(p.sac.gamma.has_value() && p.sac.num_critics.has_value()) << name;
      EXPECT_EQ(p.env, name);
      EXPECT_GT(p.steps, p.sac.warmup_steps) << name;
      EXPECT_GT(p.eval_every, 0) << name;
      const AnyEnv env = make_env(name);
      EXPECT_EQ(p.sac.gamma, discount_heuristic(env.max_episode_steps())) << name;
      // Clipped double Q: the task that can terminate (the paper's rule) and LQR-D (measured).
      const bool lqr = name == "lqr64" || name == "lqr256";
      EXPECT_EQ(p.sac.num_critics, name == "mountaincar" || lqr ? 2 : 1) << name;
      // The buffer holds every step, except on LQR-D, whose 20k-step buffer forgets the runaway
      // transitions of the first policies.
      EXPECT_EQ(p.sac.buffer_capacity, lqr ? 20'000 : p.steps) << name;
      if (paper) {
        EXPECT_EQ(p.sac.actor.hidden, 128);
        EXPECT_EQ(p.sac.actor.depth, 1);
        EXPECT_EQ(p.sac.critic.hidden, 512);
        EXPECT_EQ(p.sac.critic.depth, 2);
        EXPECT_EQ(p.sac.critic_lr, 1e-4);
      }
    }
  }
  EXPECT_DOUBLE_EQ(*env_preset("pendulum").sac.gamma, 0.975);
}

// The PPO presets validate for every task; the mean's bound loss and the entropy bonus are
// Pendulum's (with MountainCar's own bonus), the other tasks keep neither.
TEST(PpoPreset, EveryPresetIsValidAndOnlyPendulumBoundsItsMean) {
  for (const auto& name : env_names()) {
    const PpoPreset p = ppo_preset(name);
    EXPECT_NO_THROW(validate(p.ppo)) << name;
    ASSERT_TRUE(p.ppo.gamma.has_value()) << name;
    EXPECT_EQ(p.ppo.lr_anneal_steps, p.steps) << name;
    EXPECT_EQ(p.ppo.mean_bound_coef, name == "pendulum" ? 1.0 : 0.0) << name;
    const bool bonus = name == "pendulum" || name == "mountaincar";
    EXPECT_EQ(p.ppo.entropy_coef, bonus ? 0.01 : 0.0) << name;
  }
  EXPECT_EQ(*ppo_preset("pendulum").ppo.gamma, 0.9);
}

}  // namespace
}  // namespace examples_presets_test
}  // namespace simba_examples
