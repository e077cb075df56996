// PPO's policy network (PpoActor, models/gaussian_actor.hpp), kept under rl/ for the agents'
// includes.
#pragma once

#include "simba/models/gaussian_actor.hpp"
