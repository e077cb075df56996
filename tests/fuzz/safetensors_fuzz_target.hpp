// The network the safetensors fuzzer loads into, shared by the fuzz target and its seed generator
// so that the seeds' names and shapes fit it: Linear, LayerNorm (its scale is the tensor
// "<name>.weight"), Linear, and an RSNorm, each with non-trivial values.
#pragma once

#include <cstdint>
#include <vector>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/io/named_tensors.hpp"
#include "simba/io/safetensors.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/running_norm.hpp"

namespace simba::fuzz {

struct WeightsNet {
  WeightsNet()
      : fc1(store, "net.fc1", 3, 4),
        ln(store, "net.ln", 4),
        fc2(store, "net.fc2", 4, 2),
        norm("rsnorm", 3) {
    store.allocate();
    Rng rng(1);
    fill_standard_normal(store.values(), rng);
    Matrix<float> batch(3, 4);
    fill_standard_normal(batch, rng);
    norm.update(batch);
  }
  std::vector<NamedTensor> tensors() const { return named_tensors(store, norm); }
  // Bit-identical to `ts` (a list tensors() returned).
  bool same_as(const std::vector<NamedTensor>& ts) const {
    const std::vector<NamedTensor> now = tensors();
    if (now.size() != ts.size()) return false;
    for (std::size_t i = 0; i < now.size(); ++i)
      if (now[i].name != ts[i].name || now[i].data != ts[i].data) return false;
    return true;
  }

  ParameterStore<float> store;
  Linear<float> fc1;
  LayerNorm<float> ln;
  Linear<float> fc2;
  RunningNorm<float> norm;
};

}  // namespace simba::fuzz
