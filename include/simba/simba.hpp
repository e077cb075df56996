// Umbrella header: everything, through the umbrellas by purpose (simba/nn.hpp for networks,
// simba/rl.hpp, simba/envs.hpp, simba/analysis.hpp, simba/simbav2.hpp for SimbaV2's layers), and
// the two headers that join the RL stack with the toy tasks or the analyses.
// Prefer the one you need: simba/nn.hpp alone compiles in a fraction of the time
// (benchmarks/compile_cost.sh).
#pragma once

#include "simba/analysis.hpp"
#include "simba/envs.hpp"
#include "simba/io.hpp"
#include "simba/nn.hpp"
#include "simba/rl.hpp"
#include "simba/rl/critic_plasticity.hpp"
#include "simba/rl/env_registry.hpp"
#include "simba/simbav2.hpp"
