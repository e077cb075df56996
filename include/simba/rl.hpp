// Umbrella header for reinforcement learning: the networks of the agents, SAC, TD3/DDPG, SAC with
// SimbaV2 networks, their configs and checkpoints, the replay buffer, the training loop and its
// parts (replay-ratio schedule, evaluation, report windows, checkpoint sections). The toy tasks are
// simba/envs.hpp; the task registry (simba/rl/env_registry.hpp, every toy task) and the critic's
// plasticity probe (simba/rl/critic_plasticity.hpp, the analyses' SVD) are included by name or
// through simba/simba.hpp, so this header costs neither. A test
// (simba_umbrella_includes_all_headers) fails when a header of these folders is missing.
#pragma once

#include "simba/rl/agent_acting.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/c51_losses.hpp"
#include "simba/rl/config_description.hpp"
#include "simba/rl/deterministic_actor.hpp"
#include "simba/rl/env_checks.hpp"
#include "simba/rl/evaluate.hpp"
#include "simba/rl/gae.hpp"
#include "simba/rl/network_config_description.hpp"
#include "simba/rl/networks.hpp"
#include "simba/rl/onnx_export.hpp"
#include "simba/rl/ppo.hpp"
#include "simba/rl/ppo_actor.hpp"
#include "simba/rl/ppo_checkpoint.hpp"
#include "simba/rl/ppo_config.hpp"
#include "simba/rl/ppo_losses.hpp"
#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/replay_checkpoint.hpp"
#include "simba/rl/replay_ratio.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/sac_config.hpp"
#include "simba/rl/sac_losses.hpp"
#include "simba/rl/simbav2_checkpoint.hpp"
#include "simba/rl/simbav2_sac.hpp"
#include "simba/rl/simbav2_sac_config.hpp"
#include "simba/rl/staged_agent_checkpoint.hpp"
#include "simba/rl/step_rollback.hpp"
#include "simba/rl/td3.hpp"
#include "simba/rl/td3_checkpoint.hpp"
#include "simba/rl/td3_config.hpp"
#include "simba/rl/td3_losses.hpp"
#include "simba/rl/trainer.hpp"
#include "simba/rl/trainer_agent.hpp"
#include "simba/rl/trainer_checkpoint.hpp"
#include "simba/rl/trainer_config.hpp"
#include "simba/rl/training_log.hpp"
#include "simba/rl/transition_batch_checks.hpp"
#include "simba/rl/vector_env.hpp"
