// Helpers shared by the DMC tests.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <initializer_list>
#include <string>
#include <vector>

#include "simba/core/random.hpp"
#include "simba/dmc/dmc_env.hpp"

namespace simba::dmc::testing {

// Puts `env` in the state (qpos, qvel, ctrl; unlisted entries 0), runs mj_forward and returns the
// task's reward for it.
template <typename Env>
double reward_at(Env& env, std::initializer_list<double> qpos, std::initializer_list<double> qvel,
                 std::initializer_list<double> ctrl = {}) {
  const mjModel* m = env.model();
  mjData* d = env.mutable_data();
  mj_resetData(m, d);
  int i = 0;
  for (const double q : qpos) d->qpos[i++] = q;
  i = 0;
  for (const double v : qvel) d->qvel[i++] = v;
  i = 0;
  for (const double u : ctrl) d->ctrl[i++] = u;
  mj_forward(m, d);
  env.refresh_observation();
  return env.task().reward(m, d);
}

// Mean return of `episodes` episodes of uniform random actions in [-1, 1].
template <typename Env>
double random_policy_return(Env& env, int episodes, std::uint64_t seed) {
  Rng rng(seed);
  Eigen::VectorXd a(env.action_dim());
  double total = 0.0;
  for (int e = 0; e < episodes; ++e) {
    env.reset(rng);
    for (;;) {
      for (Index i = 0; i < a.size(); ++i) a[i] = uniform(rng, -1.0, 1.0);
      const envs::StepResult r = env.step(a);
      total += r.reward;
      if (r.truncated || r.terminated) break;
    }
  }
  return total / episodes;
}

inline double deg(double degrees) { return degrees * 3.141592653589793 / 180.0; }

}  // namespace simba::dmc::testing
