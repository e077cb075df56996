// Loads every DMC task of an installed simba from the install's model directory (argv[1]) and runs
// one step of each.
#include <cstdio>
#include <filesystem>
#include <string>

#include "simba/dmc/registry.hpp"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  namespace fs = std::filesystem;
  const std::string found = simba::dmc::find_model_file("cheetah.xml");
  const fs::path expected = fs::weakly_canonical(fs::path(argv[1]) / "cheetah.xml");
  if (fs::weakly_canonical(found) != expected) {
    std::fprintf(stderr, "model found at %s, expected %s\n", found.c_str(), expected.c_str());
    return 1;
  }
  for (const std::string& task : simba::dmc::task_names()) {
    simba::AnyEnv env = simba::dmc::make_env(task);
    simba::Rng rng(1);
    Eigen::VectorXd observation;
    env.reset(rng, observation);
    const simba::envs::StepResult r =
        env.step(Eigen::VectorXd::Zero(env.action_dim()), observation);
    if (observation.size() != env.observation_dim()) return 1;
    std::printf("%s: reward %g\n", env.name().c_str(), r.reward);
  }
  return 0;
}
