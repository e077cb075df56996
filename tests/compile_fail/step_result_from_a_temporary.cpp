// Must not compile: a StepResult built from a vector made in the return statement, whose reference
// would dangle once step() returns (the address sanitizer once reported stack-use-after-scope for
// such an environment).
// expect: deleted (function|constructor)[^(]*StepResult
#include "simba/rl/envs/environment.hpp"

struct FreshObservation {
  simba::envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    return {Eigen::VectorXd::Constant(3, action[0]), 0.0, false, false};
  }
};

int main() {
  FreshObservation env;
  (void)env.step(Eigen::VectorXd::Zero(1));
}
