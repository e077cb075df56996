// Cost of one environment step of each DMC task, and the return of a uniform random policy.
//
//   dmc_step_cost [episodes] [action_repeat]     (defaults 20 and 1)
//
// For each task: `episodes` episodes of uniform random actions in [-1, 1] (a new draw every agent
// step), timed with a steady clock; prints microseconds per dm_control step (one control step:
// the task's physics substeps plus mj_step1, reward and observation; resets not counted), the
// reset's cost and the mean and range of the episode returns. One thread; run it on an idle
// machine (docs/dmc.md has the table).
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "simba/core/random.hpp"
#include "simba/dmc/registry.hpp"

int main(int argc, char** argv) {
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 20;
  const int repeat = argc > 2 ? std::atoi(argv[2]) : 1;
  if (episodes < 1 || repeat < 1) {
    std::fprintf(stderr, "usage: dmc_step_cost [episodes >= 1] [action_repeat >= 1]\n");
    return 2;
  }
  using Clock = std::chrono::steady_clock;
  std::printf(
      "| task | nq/nv/nu | obs | substeps | us per env step | us per reset | random return "
      "(mean, min-max) |\n|---|---|---:|---:|---:|---:|---|\n");
  for (const std::string& task : simba::dmc::task_names()) {
    simba::AnyEnv env = simba::dmc::make_env(task, simba::dmc::DmcOptions{repeat, {}});
    simba::Rng rng(12345);
    Eigen::VectorXd a(env.action_dim());
    double step_seconds = 0.0, reset_seconds = 0.0, total = 0.0;
    double lo = 1e300, hi = -1e300;
    long long env_steps = 0;
    for (int e = 0; e < episodes; ++e) {
      const auto r0 = Clock::now();
      env.reset(rng);
      const auto r1 = Clock::now();
      reset_seconds += std::chrono::duration<double>(r1 - r0).count();
      double ret = 0.0;
      for (;;) {
        for (simba::Index i = 0; i < a.size(); ++i) a[i] = simba::uniform(rng, -1.0, 1.0);
        const auto s0 = Clock::now();
        const simba::envs::StepResult r = env.step(a);
        step_seconds += std::chrono::duration<double>(Clock::now() - s0).count();
        ret += r.reward;
        if (r.truncated || r.terminated) break;
      }
      env_steps += simba::dmc::kEpisodeEnvSteps;
      total += ret;
      lo = std::min(lo, ret);
      hi = std::max(hi, ret);
    }
    const mjModel* m = nullptr;
    int substeps = 0;
    if (auto* x = env.get<simba::dmc::CartpoleSwingup>()) m = x->model(), substeps = 1;
    if (auto* x = env.get<simba::dmc::PendulumSwingup>()) m = x->model(), substeps = 1;
    if (auto* x = env.get<simba::dmc::CheetahRun>()) m = x->model(), substeps = 1;
    if (auto* x = env.get<simba::dmc::WalkerWalk>()) m = x->model(), substeps = 10;
    std::printf("| %s | %d/%d/%d | %lld | %d | %.1f | %.0f | %.1f (%.1f-%.1f) |\n", task.c_str(),
                m ? m->nq : 0, m ? m->nv : 0, m ? m->nu : 0,
                static_cast<long long>(env.observation_dim()), substeps,
                1e6 * step_seconds / static_cast<double>(env_steps), 1e6 * reset_seconds / episodes,
                total / episodes, lo, hi);
  }
  return 0;
}
