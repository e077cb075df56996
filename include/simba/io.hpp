// Umbrella header for weights in and out (io/): named tensors of a network's parameter store and
// RSNorm statistics, safetensors files on streams, memory and files, and the ONNX export of a
// policy. Kept out of simba/nn.hpp, whose users pay for its parsing only when they include this.
// A test (simba_umbrella_includes_all_headers) fails when a header of io/ is missing.
#pragma once

#include "simba/io/named_tensors.hpp"
#include "simba/io/onnx.hpp"
#include "simba/io/protobuf.hpp"
#include "simba/io/safetensors.hpp"
#include "simba/io/tensor.hpp"
