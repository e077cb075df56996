// Shared fixtures of the tests that run the training loop on tiny networks.
#pragma once

#include <cstdint>

#include "simba/rl/sac_config.hpp"
#include "simba/rl/trainer.hpp"

namespace simba_test {

// SimBa actor h8 and critic h16 (1 block each), batch 16, 20 warm-up steps, one update per step,
// lr 1e-3, one critic, gamma 0.99 (set, so that agents can be built from bare dimensions): cheap
// enough to train a few hundred steps in a test.
inline simba::SacConfig tiny_sac_config(std::uint64_t seed = 7) {
  simba::SacConfig c;
  c.actor = {"simba", 8, 1};
  c.critic = {"simba", 16, 1};
  c.batch_size = 16;
  c.buffer_capacity = 1000;
  c.warmup_steps = 20;
  c.replay_ratio = 1.0;
  c.actor_lr = c.critic_lr = c.temperature_lr = 1e-3;
  c.num_critics = 1;
  c.gamma = 0.99;
  c.seed = seed;
  return c;
}

// A loop that never evaluates (no evaluation engine or env is touched).
inline simba::TrainerConfig quiet_loop() {
  simba::TrainerConfig t;
  t.eval_every = 0;
  t.eval_at_start = false;
  t.eval_episodes = 1;
  return t;
}

}  // namespace simba_test
