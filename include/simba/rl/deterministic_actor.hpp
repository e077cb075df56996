// The deterministic policy network of DDPG and TD3 (DeterministicActor, models/actor.hpp), kept
// under rl/ for the agents' includes.
#pragma once

#include "simba/models/actor.hpp"
