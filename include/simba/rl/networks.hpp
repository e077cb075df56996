// SAC's actor and critic networks, kept under rl/ for the agents' includes; they live in models/
// (simba/nn.hpp), which a loop of your own includes without the RL stack.
#pragma once

#include "simba/models/actor.hpp"
#include "simba/models/critic.hpp"
#include "simba/models/network_config.hpp"
