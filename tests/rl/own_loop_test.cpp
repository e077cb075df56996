// The Trainer's parts in a loop of one's own (docs/guide.md, examples/sac_on_your_env.cpp): the
// replay-ratio schedule (ReplayRatio), the replay buffer, the seed streams (derive_seed) and
// evaluate_policy, composed by hand, give the Trainer's run bit for bit.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdint>

#include "simba/core/random.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/evaluate.hpp"
#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/replay_ratio.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/trainer.hpp"
#include "support/tiny_sac.hpp"

namespace simba {
namespace own_loop_test {
namespace {

using envs::Pendulum;

// Trains `agent` for `steps` env steps as Trainer::step does, without evaluations.
void own_loop(Sac<float>& agent, std::int64_t steps) {
  const SacConfig& c = agent.config();
  Pendulum env;
  Rng rng(derive_seed(c.seed, 1)), env_rng(derive_seed(c.seed, 2));  // the trainer's streams
  ReplayBuffer<float> buffer(c.buffer_capacity, agent.observation_dim(), agent.action_dim());
  ReplayBuffer<float>::Batch batch;
  ReplayRatio schedule(c.replay_ratio, c.warmup_steps);
  Eigen::VectorXd obs(agent.observation_dim()), next(agent.observation_dim());
  Eigen::VectorXd action(agent.action_dim());
  env.reset(env_rng, obs);
  for (std::int64_t t = 0; t < steps; ++t) {
    agent.observe(obs);  // RSNorm statistics, warm-up included
    if (schedule.next_is_warmup()) {
      for (Index i = 0; i < action.size(); ++i) action[i] = uniform(rng, -1.0, 1.0);
    } else {
      agent.act(obs, /*deterministic=*/false, action);
    }
    const envs::StepResult r = env.step(action, next);
    buffer.add(obs, action, r.reward, next, r.terminated, r.truncated);
    if (r.terminated || r.truncated)
      env.reset(env_rng, obs);
    else
      obs.swap(next);
    for (std::int64_t n = schedule.step(); n > 0; --n) {
      buffer.sample(c.batch_size, rng, batch);
      agent.update(batch);
    }
  }
}

TEST(OwnLoop, ReplayRatioAndEvaluatePolicyReproduceTheTrainerBitForBit) {
  SacConfig c = simba_test::tiny_sac_config(3);
  c.warmup_steps = 30;
  c.replay_ratio = 0.7;  // fractional: some steps run no update, some one
  Sac<float> by_trainer(3, 1, c), by_hand(3, 1, c);
  TrainerConfig loop = simba_test::quiet_loop();  // no evaluation during training
  loop.eval_episodes = 2;
  Trainer<Pendulum> trainer(by_trainer, Pendulum(), Pendulum(), loop);
  const std::int64_t steps = 230;  // past the first episode's end (200 steps)
  trainer.train(steps);
  own_loop(by_hand, steps);

  EXPECT_EQ(by_hand.updates(), by_trainer.updates());
  EXPECT_EQ(by_hand.updates(), ReplayRatio(0.7, 30).updates_through(steps));
  EXPECT_EQ(parameter_checksum(by_hand), parameter_checksum(by_trainer));

  // The trainer's evaluation is evaluate_policy with the deterministic action and stream 3.
  Pendulum eval_env;
  Rng eval_rng(derive_seed(c.seed, 3));
  const auto policy = [&](const Eigen::VectorXd& o) { return by_hand.act(o, true); };
  const EvalResult own = evaluate_policy<float>(eval_env, policy, 2, eval_rng);
  const EvalResult theirs = trainer.evaluate();
  EXPECT_EQ(own.returns, theirs.returns);
  EXPECT_EQ(own.mean, theirs.mean);
}

}  // namespace
}  // namespace own_loop_test
}  // namespace simba
