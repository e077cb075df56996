// A user's own environment with the Trainer, through rl/trainer.hpp alone (no toy task is
// included): it is checkpointed through the EnvCheckpoint hook specialised next to the type, and
// a Trainer over an environment without the hook refuses checkpoints.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "simba/rl/trainer.hpp"

namespace user {

// A 1-D point pushed by the action towards the origin, with noisy dynamics from its own engine
// (so that a resume is bit-identical only if that engine is restored too).
class Drift {
 public:
  simba::Index observation_dim() const { return 2; }
  simba::Index action_dim() const { return 1; }
  int max_episode_steps() const { return 25; }
  bool can_terminate() const { return false; }
  const Eigen::VectorXd& reset(simba::Rng& rng) {
    x_ = simba::uniform(rng, -1.0, 1.0);
    t_ = 0;
    return observe();
  }
  simba::envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    x_ += 0.1 * action[0] + 0.01 * simba::standard_normal(noise_);
    ++t_;
    return {observe(), -x_ * x_, false, t_ == max_episode_steps()};
  }

  // State access for the checkpoint hook.
  double x() const { return x_; }
  int t() const { return t_; }
  const simba::Rng& noise() const { return noise_; }
  void restore(double x, int t, const simba::Rng& noise) {
    x_ = x;
    t_ = t;
    noise_ = noise;
    observe();
  }

 private:
  const Eigen::VectorXd& observe() {
    obs_[0] = x_;
    obs_[1] = static_cast<double>(t_) / max_episode_steps();
    return obs_;
  }
  double x_ = 0;
  int t_ = 0;
  simba::Rng noise_{123};
  Eigen::VectorXd obs_ = Eigen::VectorXd::Zero(2);
};

// Same dynamics, no checkpoint hook.
class Unsaveable : public Drift {};

}  // namespace user

// The hook, next to the user's type.
template <>
struct simba::EnvCheckpoint<user::Drift> {
  struct State {
    double x = 0;
    int t = 0;
    Rng noise;
  };
  static void write(CheckpointWriter& w, const user::Drift& env) {
    detail::write_episode_clock(w, env.max_episode_steps(), env.t());
    w.write_f64(env.x());
    w.write_string(rng_state(env.noise()));
  }
  static State read(SectionReader& r, const user::Drift& env) {
    State s;
    s.t = detail::read_episode_clock(r, env.max_episode_steps());
    s.x = r.read_finite_f64("x");
    s.noise = r.read_rng("noise engine");
    return s;
  }
  static void apply(user::Drift& env, const State& s) { env.restore(s.x, s.t, s.noise); }
};

namespace simba {
namespace trainer_user_env_test {
namespace {

SacConfig tiny_config() {
  SacConfig c;
  c.actor = {"mlp", 8, 1};
  c.critic = {"mlp", 8, 1};
  c.batch_size = 8;
  c.buffer_capacity = 64;
  c.warmup_steps = 20;
  c.num_critics = 1;
  c.gamma = 0.99;
  c.seed = 3;
  return c;
}

TrainerConfig no_eval() {
  TrainerConfig t;
  t.eval_every = 0;
  return t;
}

static_assert(has_env_checkpoint_v<user::Drift>);
static_assert(!has_env_checkpoint_v<user::Unsaveable>);

TEST(TrainerUserEnv, AUserEnvironmentWithItsOwnHookResumesBitIdentically) {
  Sac<float> straight_agent(2, 1, tiny_config());
  Trainer<user::Drift> straight(straight_agent, user::Drift(), user::Drift(), no_eval());
  straight.train(90);

  std::stringstream io;
  {
    Sac<float> first_agent(2, 1, tiny_config());
    Trainer<user::Drift> first(first_agent, user::Drift(), user::Drift(), no_eval());
    first.train(47);  // mid-episode
    first.save_checkpoint(io);
  }
  Sac<float> agent(2, 1, tiny_config());
  Trainer<user::Drift> resumed(agent, user::Drift(), user::Drift(), no_eval());
  resumed.load_checkpoint(io);
  EXPECT_EQ(resumed.env_steps(), 47);
  resumed.train(90);
  EXPECT_GT(agent.updates(), 0);
  EXPECT_EQ(parameter_checksum(agent), parameter_checksum(straight_agent));
  EXPECT_EQ(resumed.observation(), straight.observation());
  EXPECT_EQ(rng_state(resumed.train_env().noise()), rng_state(straight.train_env().noise()));
}

TEST(TrainerUserEnv, AnEnvironmentWithoutAHookTrainsButRefusesCheckpoints) {
  Sac<float> agent(2, 1, tiny_config());
  Trainer<user::Unsaveable> t(agent, user::Unsaveable(), user::Unsaveable(), no_eval());
  t.train(30);
  EXPECT_EQ(t.env_steps(), 30);
  TrainerConfig periodic = no_eval();
  periodic.checkpoint_every = 10;
  periodic.checkpoint_path = ::testing::TempDir() + "unsaveable.ckpt";
  Sac<float> other(2, 1, tiny_config());
  try {
    Trainer<user::Unsaveable> refused(other, user::Unsaveable(), user::Unsaveable(), periodic);
    ADD_FAILURE() << "accepted periodic checkpoints without an EnvCheckpoint hook";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("EnvCheckpoint"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace trainer_user_env_test
}  // namespace simba
