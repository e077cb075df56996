// Must not compile: an environment whose reset() returns its observation (the contract before the
// caller's vector: a reference to a vector built in the function dangles). The trainer names the
// member and the form it needs.
// expect: environment: needs `void reset\(Rng&, Eigen::VectorXd& observation\)`
#include "simba/rl/trainer.hpp"

struct ResetReturnsObservation {
  simba::Index observation_dim() const { return 1; }
  simba::Index action_dim() const { return 1; }
  int max_episode_steps() const { return 10; }
  bool can_terminate() const { return false; }
  Eigen::VectorXd reset(simba::Rng&) { return Eigen::VectorXd::Zero(1); }
  simba::envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>&,
                               Eigen::VectorXd& observation) {
    observation.setZero(1);
    return {0.0, false, false};
  }
};

int main() {
  simba::Sac<float> agent(1, 1);
  simba::Trainer<ResetReturnsObservation> trainer(agent, ResetReturnsObservation{},
                                                  ResetReturnsObservation{});
}
