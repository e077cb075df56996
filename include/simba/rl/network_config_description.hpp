// The description of NetworkConfig (rl/config_description.hpp): its three fields, all of the
// architecture kind, with their per-field bounds. The one cross-field rule (an "mlp" has at least
// one layer; a "simba" may have 0 blocks) stays in validate(NetworkConfig), which the agents'
// validate() calls after validate_fields(). Kept in its own header so that it follows NetworkConfig
// wherever that struct is declared (it only needs rl/networks.hpp to provide it).
#pragma once

#include "simba/rl/config_description.hpp"
#include "simba/rl/networks.hpp"

namespace simba {

template <class C, class V, detail::if_config_t<C, NetworkConfig> = 0>
void describe_config(C& n, V&& visit) {
  constexpr FieldKind kArch = FieldKind::kArchitecture;
  visit(FieldInfo{"", "arch", kArch, FieldBound::either("simba", "mlp"), "encoder: simba | mlp"},
        n.arch);
  visit(FieldInfo{"", "hidden", kArch, FieldBound::at_least(1), "encoder width"}, n.hidden);
  visit(FieldInfo{"", "depth", kArch, FieldBound::at_least(0),
                  "simba: residual blocks (>= 0); mlp: Linear+ReLU layers (>= 1)"},
        n.depth);
}

}  // namespace simba
