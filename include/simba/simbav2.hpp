// Umbrella header for SimbaV2 (Lee et al., 2025, "Hyperspherical Normalization for Scalable Deep
// Reinforcement Learning"): the hyperspherical layers, the encoder, the heads and the actor and
// critic networks. Kept out of simba/nn.hpp, whose compile cost it would raise; simba/simba.hpp
// includes it. A test (simba_umbrella_includes_all_headers) fails when a header of v2/ is missing.
#pragma once

#include "simba/v2/categorical_cross_entropy.hpp"
#include "simba/v2/categorical_projection.hpp"
#include "simba/v2/hyper_categorical_value_head.hpp"
#include "simba/v2/hyper_dense.hpp"
#include "simba/v2/hyper_embedder.hpp"
#include "simba/v2/hyper_head_branch.hpp"
#include "simba/v2/hyper_lerp_block.hpp"
#include "simba/v2/hyper_normalize.hpp"
#include "simba/v2/hyper_tanh_gaussian_head.hpp"
#include "simba/v2/reward_scaler.hpp"
#include "simba/v2/scaler.hpp"
#include "simba/v2/simbav2_encoder.hpp"
#include "simba/v2/simbav2_networks.hpp"
