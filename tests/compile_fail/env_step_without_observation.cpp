// Must not compile: a step() that does not take the caller's observation vector (the contract
// before it, whose StepResult referred to the environment's memory). The trainer names the member
// and the form it needs.
// expect: environment: needs `StepResult step\(.*action, Eigen::VectorXd& observation\)`
#include "simba/rl/trainer.hpp"

struct StepWithoutObservation {
  simba::Index observation_dim() const { return 1; }
  simba::Index action_dim() const { return 1; }
  int max_episode_steps() const { return 10; }
  bool can_terminate() const { return false; }
  void reset(simba::Rng&, Eigen::VectorXd& observation) { observation.setZero(1); }
  simba::envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>&) {
    return {0.0, false, false};
  }
};

int main() {
  simba::Sac<float> agent(1, 1);
  simba::Trainer<StepWithoutObservation> trainer(agent, StepWithoutObservation{},
                                                 StepWithoutObservation{});
}
