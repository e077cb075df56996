// The rule that nothing saves a checkpoint its own loader would refuse: a state that is no longer
// representable (a parameter, an optimiser moment or a logged loss sum that overflowed to inf or
// became NaN, a counter past its bound) is refused when saving, with the loader's own message,
// instead of being written and refused on the next load.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

#include "simba/core/checkpoint.hpp"

namespace simba {

// Thrown when a state cannot be saved because loading it would be refused. what() says what was
// being saved and the loader's reason (e.g. "... sac.critic0.optim: exp_avg_sq must be finite").
// Nothing was written.
class UnsavableStateError : public std::domain_error {
 public:
  using std::domain_error::domain_error;
};

// Runs `verify(reader)` on a reader of the image `w` holds (a copy of it, so that `w` can still be
// written); `verify` is the loader's staged read, which validates without changing anything. A
// CheckpointError it throws becomes an UnsavableStateError naming `what` (e.g. "Sac agent") and the
// loader's reason.
template <class Verify>
void require_loadable(CheckpointWriter& w, const std::string& what, Verify&& verify) {
  static const std::string kName = "<state being saved>";
  const CheckpointReader reader = CheckpointReader::from_memory(w.bytes(), kName);
  try {
    std::forward<Verify>(verify)(reader);
  } catch (const CheckpointError& e) {
    // what() is "checkpoint '<name>': <kind>: <detail>"; the name says nothing here.
    std::string reason = e.what();
    const std::string prefix = "checkpoint '" + kName + "': ";
    if (reason.compare(0, prefix.size(), prefix) == 0) reason.erase(0, prefix.size());
    throw UnsavableStateError("cannot save the " + what +
                              ": its state would be refused on loading (" + reason +
                              "); nothing was written");
  }
}

}  // namespace simba
