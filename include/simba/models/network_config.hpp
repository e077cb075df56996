// Which encoder a SimBa-side network uses (SimBa or the MLP baseline, chosen at run time), and the
// factory that builds it.
#pragma once

#include <memory>
#include <string>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/types.hpp"
#include "simba/models/encoder.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/simba_encoder.hpp"

namespace simba {

// For "simba", `depth` is the number of residual blocks (may be 0); for "mlp", the number of
// Linear+ReLU layers (at least 1).
struct NetworkConfig {
  std::string arch = "simba";
  Index hidden = 128;
  Index depth = 1;
};

inline void validate(const NetworkConfig& c, const std::string& where) {
  require(c.arch == "simba" || c.arch == "mlp", where,
          "arch must be \"simba\" or \"mlp\", got \"" + c.arch + "\"");
  require(c.hidden > 0, where, "hidden width must be positive");
  require(c.arch == "simba" ? c.depth >= 0 : c.depth >= 1, where,
          c.arch == "simba" ? "the number of blocks must be >= 0"
                            : "the number of layers must be >= 1");
}

// The encoder `c` describes, registering `<name>.*` into store; validates c first (errors name
// `name`).
template <typename Scalar>
std::unique_ptr<Encoder<Scalar>> make_encoder(ParameterStore<Scalar>& store,
                                              const std::string& name, Index input_dim,
                                              const NetworkConfig& c) {
  validate(c, name);
  if (c.arch == "simba")
    return std::make_unique<SimbaEncoder<Scalar>>(store, name, input_dim, c.hidden, c.depth);
  return std::make_unique<MlpEncoder<Scalar>>(store, name, input_dim, c.hidden, c.depth);
}

}  // namespace simba
