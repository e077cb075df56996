// Must not compile: Trainer's second parameter is the agent type, so a scalar there is refused
// with the spelling to use instead, not read as Sac of it.
// expect: Trainer<Env, Agent>: the second parameter is the agent type
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/trainer.hpp"

int main() {
  simba::Sac<double> agent(simba::envs::Pendulum(), simba::SacConfig{});
  simba::Trainer<simba::envs::Pendulum, double> trainer(agent, simba::envs::Pendulum(),
                                                        simba::envs::Pendulum());
}
