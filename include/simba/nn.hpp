// Umbrella header for networks: the core (types, parameter store, initialisers, random engines,
// errors, checkpoints), the layers, the models and the optimisers. Nothing of the RL stack, the toy
// tasks or the analyses (their FFT and decompositions): include simba/rl.hpp, simba/envs.hpp or
// simba/analysis.hpp for those, or simba/simba.hpp for everything.
// A test (simba_umbrella_includes_all_headers) fails when a header of these folders is missing.
#pragma once

#include "simba/core/atomic_file.hpp"
#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/crc32.hpp"
#include "simba/core/denormals.hpp"
#include "simba/core/error.hpp"
#include "simba/core/gemm.hpp"
#include "simba/core/init.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/layers/residual_block.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/layers/running_norm_checkpoint.hpp"
#include "simba/layers/sequential.hpp"
#include "simba/models/encoder.hpp"
#include "simba/models/heads.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/network.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/squashed_gaussian.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/models/value_head.hpp"
#include "simba/nn/network_checkpoint.hpp"
#include "simba/optim/adamw.hpp"
#include "simba/optim/adamw_checkpoint.hpp"
