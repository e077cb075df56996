// A policy trained in PyTorch, acting in C++: loads the state_dict examples/torch_policy.py saved
// (benchmarks/pytorch/simba_torch.py's Actor) into simba's Actor through the documented name map
// (docs/weights.md#pytorch) and acts on the observations PyTorch acted on.
//
//   /usr/bin/python3 examples/torch_policy.py /tmp && build/examples/torch_policy_in_cpp /tmp
//
// Prints simba's actions and their largest difference from PyTorch's, relative to the largest
// action; exits 1 above 1e-5 (float32).
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "simba/io/named_tensors.hpp"
#include "simba/io/safetensors.hpp"
#include "simba/rl/networks.hpp"

// A float32 tensor [rows, cols] of `file` as simba's cols x rows matrix: the same bytes (PyTorch
// is batch-first in C order, simba features x batch in column-major order).
simba::Matrix<float> matrix(const simba::Safetensors& file, const std::string& name) {
  for (const simba::NamedTensor& t : file.tensors)
    if (t.name == name && t.dtype == simba::DType::kF32 && t.shape.size() == 2) {
      simba::Matrix<float> m(t.shape[1], t.shape[0]);
      std::memcpy(m.data(), t.data.data(), t.data.size());
      return m;
    }
  throw std::runtime_error("no float32 matrix '" + name + "'");
}

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : ".";
  // The actor PyTorch built: observation 3, action 1, width 64, 1 block.
  simba::Rng rng(0);
  simba::Actor<float> actor(3, 1, {"simba", 64, 1}, rng);

  // PyTorch's names -> simba's (docs/weights.md#pytorch); strict: every tensor given, no other.
  simba::LoadOptions options;
  options.name_map = {{"encoder.", "actor.encoder."},
                      {"encoder.blocks.0.", "actor.encoder.block0."},
                      {"mean.", "actor.head.mean."},
                      {"log_std.", "actor.head.log_std."}};
  const simba::LoadReport report = simba::load_named_tensors(
      actor.params(), simba::load_safetensors(dir + "/torch_actor.safetensors").tensors, options);
  std::printf("simba: loaded %zu tensors from %s/torch_actor.safetensors\n", report.loaded.size(),
              dir.c_str());

  // Acting: the deterministic action tanh(mean) for a batch of observations (one per column).
  const simba::Safetensors io = simba::load_safetensors(dir + "/torch_actions.safetensors");
  const simba::Matrix<float> obs = matrix(io, "observation");
  const simba::Matrix<float> action = actor.deterministic(obs);
  const simba::Matrix<float> torch_action = matrix(io, "action");

  std::printf("simba: actions");
  for (Eigen::Index i = 0; i < action.cols(); ++i) std::printf(" %.6f", action(0, i));
  const double scale = std::max(1e-30f, torch_action.cwiseAbs().maxCoeff());
  const double error = (action - torch_action).cwiseAbs().maxCoeff() / scale;
  std::printf("\nlargest difference from PyTorch: %.2g of the largest action (bound 1e-5)\n",
              error);
  return error <= 1e-5 ? 0 : 1;
}
