// SAC with SimBa on your own environment: a copy-and-edit starting point.
//
// 1. Write a type with the environment concept's members (include/simba/rl/envs/environment.hpp):
//    sizes, the two task facts (episode length, whether it can terminate), reset and step, which
//    write the observation into the caller's vector.
// 2. Build the agent from it: the discount and the number of critics follow from the task as in
//    the SimBa paper (agent.config() shows the values used); every other default is the paper's.
// 3. Train with simba::Trainer (warm-up, RSNorm, replay, evaluation, checkpoints), or in a loop of
//    your own from the same parts (own_loop below): the replay-ratio schedule, the replay buffer,
//    observe/act/update and evaluate_policy.
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "simba/rl/envs/environment.hpp"
#include "simba/rl/evaluate.hpp"
#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/replay_ratio.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/trainer.hpp"

// A point mass on a line, to be brought to rest at 0. Observation (position, velocity); action a
// force in [-1, 1]; reward -x^2 - 0.1 a^2. Leaving [-2, 2] terminates the episode, 100 steps
// truncate it. Copyable, so the trainer can undo a step it refuses.
class PointMass {
 public:
  simba::Index observation_dim() const { return 2; }
  simba::Index action_dim() const { return 1; }
  int max_episode_steps() const { return clock_.max_steps(); }
  bool can_terminate() const { return true; }

  void reset(simba::Rng& rng, Eigen::VectorXd& observation) {
    clock_.start();
    x_ = simba::uniform(rng, -1.5, 1.5);
    v_ = 0;
    observation.resize(2);  // the caller's vector already has this size: no allocation
    observation << x_, v_;
  }

  simba::envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action,
                               Eigen::VectorXd& observation) {
    clock_.require_running();
    simba::envs::check_action("PointMass", action, 1);
    const double force = simba::envs::clip(action[0], -1.0, 1.0);
    v_ += 0.1 * force;
    x_ += 0.1 * v_;
    observation.resize(2);
    observation << x_, v_;
    const bool terminated = std::abs(x_) > 2.0;
    const bool truncated = clock_.advance(terminated);
    return {-x_ * x_ - 0.1 * force * force, terminated, truncated};
  }

 private:
  simba::envs::EpisodeClock clock_{"PointMass", 100};
  double x_ = 0, v_ = 0;
};

// The Trainer's loop written out (with the Trainer's seed streams it gives the same agent bit for
// bit: tests/rl/own_loop_test.cpp). Returns the mean return of 5 deterministic episodes.
double own_loop(simba::Sac<float>& agent, std::int64_t steps) {
  const simba::SacConfig& c = agent.config();
  PointMass env;
  simba::Rng rng(1), env_rng(2);
  simba::ReplayBuffer<float> buffer(c.buffer_capacity, env.observation_dim(), env.action_dim());
  simba::ReplayBuffer<float>::Batch batch;
  simba::ReplayRatio schedule(c.replay_ratio, c.warmup_steps);  // no updates in warm-up
  Eigen::VectorXd obs(2), next(2), action(1);
  env.reset(env_rng, obs);
  for (std::int64_t t = 0; t < steps; ++t) {
    agent.observe(obs);  // the RSNorm statistics, once per step
    if (schedule.next_is_warmup())
      action[0] = simba::uniform(rng, -1.0, 1.0);
    else
      agent.act(obs, /*deterministic=*/false, action);
    const simba::envs::StepResult r = env.step(action, next);
    buffer.add(obs, action, r.reward, next, r.terminated, r.truncated);
    if (r.terminated || r.truncated)
      env.reset(env_rng, obs);
    else
      obs.swap(next);
    for (std::int64_t n = schedule.step(); n > 0; --n) {  // replay_ratio updates per step
      buffer.sample(c.batch_size, rng, batch);
      agent.update(batch);
    }
  }
  PointMass eval_env;
  simba::Rng eval_rng(3);
  const auto policy = [&](const Eigen::VectorXd& o) { return agent.act(o, true); };
  return simba::evaluate_policy<float>(eval_env, policy, 5, eval_rng).mean;
}

int main() {
  // One thread: at these sizes Eigen's OpenMP threads cost more than they gain.
  Eigen::setNbThreads(1);
  simba::SacConfig config;  // the paper's table; gamma and num_critics left to the task
  // Smaller networks and a shorter warm-up than the paper's, so that this runs in seconds.
  config.actor = {"simba", 32, 1};
  config.critic = {"simba", 64, 1};
  config.actor_lr = config.critic_lr = config.temperature_lr = 1e-3;
  config.batch_size = 128;
  config.buffer_capacity = 10'000;
  config.warmup_steps = 1'000;
  config.replay_ratio = 1.0;
  config.seed = 0;

  simba::Sac<float> agent(PointMass(), config);
  std::printf("resolved from the task: gamma %.3f (discount_heuristic(100)), %d critics\n",
              *agent.config().gamma, agent.num_critics());

  simba::TrainerConfig loop;
  loop.eval_every = 1'000;
  loop.eval_episodes = 5;
  simba::TrainerCallbacks callbacks;
  callbacks.on_report = [](const simba::TrainingReport& r) {
    std::printf("step %5lld  updates %5lld  eval return %8.2f +- %.2f\n",
                static_cast<long long>(r.env_step), static_cast<long long>(r.updates),
                r.eval_return_mean, r.eval_return_std);
  };
  simba::Trainer<PointMass> trainer(agent, PointMass(), PointMass(), loop, callbacks);
  trainer.train(6'000);

  // Acting for several observations at once (a vectorised environment): one column each.
  Eigen::MatrixXd states(2, 3);
  states << -1.0, 0.0, 1.0,  // positions
      0.0, 0.0, 0.0;         // velocities
  const Eigen::MatrixXd forces = agent.act_batch(states, /*deterministic=*/true);
  std::printf("deterministic forces at x = -1, 0, 1: %.2f %.2f %.2f\n", forces(0, 0), forces(0, 1),
              forces(0, 2));

  simba::Sac<float> own(PointMass(), config);
  std::printf("own loop, 6000 steps: eval return %.2f\n", own_loop(own, 6'000));
  return 0;
}
