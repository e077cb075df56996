// Cost of one environment step of each DMC task, and the return of a uniform random policy.
//
//   dmc_step_cost [episodes] [action_repeat]     (defaults 20 and 1)
//
// For each task: `episodes` episodes of uniform random actions in [-1, 1] (a new draw every agent
// step), timed in the thread's CPU time (so that other processes on a shared machine count
// little); prints microseconds per dm_control step (one control step: the task's physics substeps
// plus mj_step1, reward and observation, and the action draw; resets not counted), the reset's
// cost and the mean and range of the episode returns. One thread (docs/dmc.md has the table).
#include <Eigen/Core>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>

#include "simba/core/random.hpp"
#include "simba/dmc/registry.hpp"

namespace {

double thread_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

template <typename Env>
void measure(int episodes, int repeat) {
  Env env(simba::dmc::DmcOptions{repeat, {}});
  const mjModel* m = env.model();
  simba::Rng rng(12345);
  Eigen::VectorXd a(env.action_dim());
  double step_seconds = 0.0, reset_seconds = 0.0, total = 0.0, lo = 1e300, hi = -1e300;
  for (int e = 0; e < episodes; ++e) {
    const double t0 = thread_seconds();
    env.reset(rng);
    const double t1 = thread_seconds();
    double ret = 0.0;
    for (;;) {
      for (simba::Index i = 0; i < a.size(); ++i) a[i] = simba::uniform(rng, -1.0, 1.0);
      const simba::envs::StepResult r = env.step(a);
      ret += r.reward;
      if (r.truncated || r.terminated) break;
    }
    const double t2 = thread_seconds();
    reset_seconds += t1 - t0;
    step_seconds += t2 - t1;
    total += ret;
    lo = std::min(lo, ret);
    hi = std::max(hi, ret);
  }
  const double env_steps = static_cast<double>(episodes) * simba::dmc::kEpisodeEnvSteps;
  std::printf("| %s | %d/%d/%d | %lld | %d | %.1f | %.0f | %.1f (%.1f-%.1f) |\n", Env::kName + 4,
              m->nq, m->nv, m->nu, static_cast<long long>(env.observation_dim()), Env::sub_steps(),
              1e6 * step_seconds / env_steps, 1e6 * reset_seconds / episodes, total / episodes, lo,
              hi);
}

}  // namespace

int main(int argc, char** argv) {
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 20;
  const int repeat = argc > 2 ? std::atoi(argv[2]) : 1;
  if (episodes < 1 || repeat < 1) {
    std::fprintf(stderr, "usage: dmc_step_cost [episodes >= 1] [action_repeat >= 1]\n");
    return 2;
  }
  std::printf(
      "| task | nq/nv/nu | obs | substeps | us per env step | us per reset | random return "
      "(mean, min-max) |\n|---|---|---:|---:|---:|---:|---|\n");
  namespace d = simba::dmc;
  measure<d::CartpoleSwingup>(episodes, repeat);
  measure<d::PendulumSwingup>(episodes, repeat);
  measure<d::CheetahRun>(episodes, repeat);
  measure<d::WalkerWalk>(episodes, repeat);
  measure<d::ReacherEasy>(episodes, repeat);
  measure<d::ReacherHard>(episodes, repeat);
  measure<d::HopperStand>(episodes, repeat);
  measure<d::HopperHop>(episodes, repeat);
  measure<d::FingerSpin>(episodes, repeat);
  return 0;
}
