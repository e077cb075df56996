// Must not compile: reset() returning a fresh vector by value (its reference would dangle inside
// the trainer). The trainer names the member and what it must return.
// expect: environment: needs `const Eigen::VectorXd& reset\(Rng&\)`
#include "simba/rl/trainer.hpp"

struct ResetByValue {
  simba::Index observation_dim() const { return 1; }
  simba::Index action_dim() const { return 1; }
  int max_episode_steps() const { return 10; }
  bool can_terminate() const { return false; }
  Eigen::VectorXd reset(simba::Rng&) { return Eigen::VectorXd::Zero(1); }
  simba::envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>&) {
    return {obs_, 0.0, false, false};
  }
  Eigen::VectorXd obs_ = Eigen::VectorXd::Zero(1);
};

int main() {
  simba::Sac<float> agent(1, 1);
  simba::Trainer<ResetByValue> trainer(agent, ResetByValue{}, ResetByValue{});
}
