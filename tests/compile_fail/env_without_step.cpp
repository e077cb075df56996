// Must not compile: an environment without step(). The trainer names the missing member.
// expect: environment: needs `StepResult step\(.*action, Eigen::VectorXd& observation\)`
#include "simba/rl/trainer.hpp"

struct NoStep {
  simba::Index observation_dim() const { return 1; }
  simba::Index action_dim() const { return 1; }
  int max_episode_steps() const { return 10; }
  bool can_terminate() const { return false; }
  void reset(simba::Rng&, Eigen::VectorXd& observation) { observation.setZero(1); }
};

int main() {
  simba::Sac<float> agent(1, 1);
  simba::Trainer<NoStep> trainer(agent, NoStep{}, NoStep{});
}
