// The objects the checkpoint fuzzer loads into, shared by the fuzz target and the seed generator
// so that the seeds fit them: a small network (Linear layers, RunningNorm, AdamW) and a small SAC
// agent with its Trainer on Pendulum, each trained a little so that every section holds real
// values.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/nn/network_checkpoint.hpp"
#include "simba/optim/adamw.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/trainer.hpp"

namespace simba::fuzz {

struct Network {
  Network() : fc1(store, "fc1", 3, 4), fc2(store, "fc2", 4, 2), norm("norm", 3) {
    store.allocate();
    opt = std::make_unique<AdamW<float>>(store, AdamWConfig{1e-2, 0.9, 0.999, 1e-8, 1e-2});
    Rng rng(1);
    fc1.reset_parameters(rng);
    fc2.reset_parameters(rng);
    Matrix<float> batch(3, 4);
    fill_standard_normal(batch, rng);
    norm.update(batch);
    fill_standard_normal(store.grads(), rng);
    opt->step();
  }
  std::vector<unsigned char> image() { return network_bytes(store, &norm, opt.get()); }

  ParameterStore<float> store;
  Linear<float> fc1, fc2;
  RunningNorm<float> norm;
  std::unique_ptr<AdamW<float>> opt;
};

inline SacConfig agent_config() {
  SacConfig c;
  c.actor = {"simba", 4, 1};
  c.critic = {"mlp", 4, 1};
  c.batch_size = 4;
  c.buffer_capacity = 16;
  c.warmup_steps = 8;
  c.num_critics = 1;
  c.gamma = 0.99;
  c.seed = 5;
  return c;
}

inline TrainerConfig trainer_config() {
  TrainerConfig t;
  t.eval_every = 0;
  return t;
}

struct Training {
  Training()
      : agent(3, 1, agent_config()),
        trainer(agent, envs::Pendulum(20), envs::Pendulum(20), trainer_config()) {
    trainer.train(30);
  }
  // The agent's sections alone: equal images mean bit-identical agents.
  std::vector<unsigned char> agent_image() {
    CheckpointWriter w;
    write_sac(w, agent);
    return w.bytes();
  }
  // The whole trainer's image with the wall clock (which advances by itself) fixed at 0.
  std::vector<unsigned char> trainer_image() {
    CheckpointWriter w;
    write_sac(w, agent);
    TrainerLoopState loop = trainer.loop_state();
    loop.wall_seconds = 0;
    CheckpointOutArchive out(w);
    describe(out, loop, trainer.state_shape());
    w.begin_section("trainer.env");
    EnvCheckpoint<envs::Pendulum>::write(w, trainer.train_env());
    write_replay_buffer(w, "trainer.replay", trainer.buffer());
    return w.bytes();
  }

  Sac<float> agent;
  Trainer<envs::Pendulum> trainer;
};

}  // namespace simba::fuzz
