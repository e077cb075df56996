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
  void reset(simba::Rng& rng, Eigen::VectorXd& observation) {
    x_ = simba::uniform(rng, -1.0, 1.0);
    t_ = 0;
    observation = observe();
  }
  simba::envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action,
                               Eigen::VectorXd& observation) {
    x_ += 0.1 * action[0] + 0.01 * simba::standard_normal(noise_);
    ++t_;
    observation = observe();
    return {-x_ * x_, false, t_ == max_episode_steps()};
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

// Builds every observation in a vector local to reset()/step(): [t, t^2] after t steps of a
// 10-step episode (with `extra` more entries when asked to write a wrong size). Handing out a
// reference to such a vector is what dangled under the contract before the caller's vector.
class LocalObservation {
 public:
  explicit LocalObservation(int extra = 0) : extra_(extra) {}
  simba::Index observation_dim() const { return 2; }
  simba::Index action_dim() const { return 1; }
  int max_episode_steps() const { return 10; }
  bool can_terminate() const { return false; }
  void reset(simba::Rng&, Eigen::VectorXd& observation) {
    t_ = 0;
    observation = make();
  }
  simba::envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>&,
                               Eigen::VectorXd& observation) {
    ++t_;
    const Eigen::VectorXd fresh = make();
    observation = fresh;
    return {static_cast<double>(t_), false, t_ == 10};
  }

 private:
  Eigen::VectorXd make() const {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(2 + extra_);
    v[0] = t_;
    v[1] = static_cast<double>(t_) * t_;
    return v;
  }
  int extra_;
  int t_ = 0;
};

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

Eigen::VectorXd after(int t) {
  Eigen::VectorXd v(2);
  v << t, static_cast<double>(t) * t;
  return v;
}

// The environment contract cannot dangle: the observations an environment builds in local
// vectors are copied into the trainer's and the evaluation's own vectors (the sanitizer build runs
// this too), and a vector of the wrong size is refused before anything is committed.
TEST(TrainerUserEnv, ObservationsBuiltInLocalVectorsReachTheTrainerIntact) {
  Sac<float> agent(2, 1, tiny_config());
  Trainer<user::LocalObservation> t(agent, user::LocalObservation(), user::LocalObservation(),
                                    no_eval());
  EXPECT_EQ(t.observation(), after(0));
  for (int step = 1; step <= 25; ++step) {
    t.step();
    EXPECT_EQ(t.observation(), after(step % 10)) << step;  // a new episode starts at 0
  }
  Rng rng(4);
  user::LocalObservation env;
  int calls = 0;
  const EvalResult r = evaluate_policy(
      env,
      [&](const Eigen::VectorXd& obs) {
        EXPECT_EQ(obs, after(calls % 10)) << calls;
        ++calls;
        return Eigen::VectorXd::Zero(1).eval();
      },
      2, rng);
  EXPECT_EQ(calls, 20);
  EXPECT_EQ(r.mean, 55.0);  // 1 + 2 + ... + 10

  Sac<float> other(2, 1, tiny_config());
  try {
    Trainer<user::LocalObservation> wrong(other, user::LocalObservation(1),
                                          user::LocalObservation(1), no_eval());
    ADD_FAILURE() << "accepted an observation of 3 values for an agent of 2";
  } catch (const std::domain_error& e) {
    EXPECT_NE(std::string(e.what()).find("an observation of 3 values, expected 2"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace trainer_user_env_test
}  // namespace simba
