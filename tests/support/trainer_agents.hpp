// Shared setup and checks of the tests that train another agent than Sac through the Trainer
// (trainer_td3_test.cpp, trainer_simbav2_test.cpp): a temporary path, the tiny Sac and the loop
// settings they pit against it, the refusal of another algorithm's checkpoint, and the
// bit-for-bit comparison of two trainers' agents and loops. Also the refusal of a bad agent image
// (td3_test.cpp, ppo_test.cpp).
#pragma once

#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "simba/core/checkpoint.hpp"
#include "simba/core/random.hpp"
#include "simba/rl/sac_config.hpp"
#include "simba/rl/trainer.hpp"

namespace simba::testing {

// A file name in the test's temporary directory: `test` names the test file, `name` the file.
inline std::string trainer_temp_path(const std::string& test, const std::string& name) {
  return ::testing::TempDir() + test + "_" + name;
}

// A tiny Sac for Pendulum: one critic, warm-up 40, half an update per step.
inline SacConfig tiny_trainer_sac() {
  SacConfig c;
  c.actor = {"simba", 8, 1};
  c.critic = {"mlp", 16, 2};
  c.num_critics = 1;
  c.gamma = 0.99;
  c.batch_size = 16;
  c.buffer_capacity = 120;
  c.warmup_steps = 40;
  c.replay_ratio = 0.5;
  c.seed = 11;
  return c;
}

// Evaluates one episode every 50 env steps.
inline TrainerConfig trainer_loop_config() {
  TrainerConfig t;
  t.eval_every = 50;
  t.eval_episodes = 1;
  return t;
}

// Loads `path` into trainer `t`, expecting a kLayout refusal whose message names this trainer's
// algorithm (`own`, e.g. "td3") and the file's sections (`other_prefix`, e.g. "sac.").
template <typename T>
void expect_refused(T& t, const std::string& path, const std::string& own,
                    const std::string& other_prefix) {
  try {
    t.load_checkpoint(path);
    ADD_FAILURE() << "a " << other_prefix << " checkpoint was accepted by a " << own << " trainer";
  } catch (const CheckpointError& e) {
    EXPECT_EQ(e.kind(), CheckpointError::Kind::kLayout);
    const std::string what = e.what();
    EXPECT_NE(what.find("this trainer's agent is " + own), std::string::npos) << what;
    EXPECT_NE(what.find("'" + other_prefix + "*'"), std::string::npos) << what;
    EXPECT_NE(what.find("another algorithm"), std::string::npos) << what;
  }
}

// Loads the agent image `bytes` (save_agent's) into `agent`, expecting a CheckpointError whose
// message names `field` (when given, e.g. the configuration field that differs) and the agent
// unchanged (its parameter_checksum).
template <typename Agent>
void expect_load_refused(Agent& agent, const std::string& bytes, const std::string& field = "") {
  const auto before = parameter_checksum(agent);
  std::stringstream image(bytes);
  try {
    load_agent(image, agent);
    ADD_FAILURE() << "a bad or other agent's image was accepted";
  } catch (const CheckpointError& e) {
    if (!field.empty()) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(parameter_checksum(agent), before);
}

// What every off-policy agent has: actor, critics and target critics, their optimisers, RSNorm,
// random engine and update count, bit for bit.
template <typename Agent>
void expect_same_agent(const Agent& x, const Agent& y) {
  EXPECT_EQ(x.actor().params().values(), y.actor().params().values());
  for (int i = 0; i < x.num_critics(); ++i) {
    EXPECT_EQ(x.critic(i).params().values(), y.critic(i).params().values()) << i;
    EXPECT_EQ(x.target_critic(i).params().values(), y.target_critic(i).params().values()) << i;
    EXPECT_EQ(x.critic_optimizer(i).exp_avg_sq(), y.critic_optimizer(i).exp_avg_sq()) << i;
  }
  EXPECT_EQ(x.actor_optimizer().exp_avg(), y.actor_optimizer().exp_avg());
  EXPECT_EQ(x.rsnorm().mean(), y.rsnorm().mean());
  EXPECT_EQ(x.rsnorm().count(), y.rsnorm().count());
  EXPECT_EQ(rng_state(x.rng()), rng_state(y.rng()));
  EXPECT_EQ(x.updates(), y.updates());
}

// The loop's own state (steps, episodes, accumulator, engine, observation, buffer) and last
// report, bit for bit.
template <typename T>
void expect_same_loop(T& a, T& b) {
  EXPECT_EQ(a.env_steps(), b.env_steps());
  EXPECT_EQ(a.episodes(), b.episodes());
  EXPECT_EQ(a.replay_accumulator(), b.replay_accumulator());
  EXPECT_EQ(rng_state(a.rng()), rng_state(b.rng()));
  EXPECT_EQ(a.observation(), b.observation());
  EXPECT_EQ(a.buffer().observations(), b.buffer().observations());
  const TrainingReport &r = a.last_report(), &s = b.last_report();
  EXPECT_EQ(r.env_step, s.env_step);
  EXPECT_EQ(r.eval_return_mean, s.eval_return_mean);
  EXPECT_EQ(r.critic_loss, s.critic_loss);
  EXPECT_EQ(r.actor_loss, s.actor_loss);
}

}  // namespace simba::testing
