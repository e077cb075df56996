// The DMC tasks by name, behind simba's type-erased AnyEnv (rl/env_registry.hpp).
//
//   AnyEnv env = dmc::make_env("cheetah-run");   // named "dmc:cheetah-run"
//
// Names: dmc::task_names(). Options (action repeat, model directory) as in dmc_env.hpp.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "simba/dmc/cartpole_swingup.hpp"
#include "simba/dmc/cheetah_run.hpp"
#include "simba/dmc/dmc_env.hpp"
#include "simba/dmc/finger_spin.hpp"
#include "simba/dmc/hopper.hpp"
#include "simba/dmc/pendulum_swingup.hpp"
#include "simba/dmc/reacher.hpp"
#include "simba/dmc/walker_walk.hpp"
#include "simba/rl/env_registry.hpp"

namespace simba::dmc {

// The tasks make_env() accepts, without the "dmc:" prefix.
inline std::vector<std::string> task_names() {
  return {"cartpole-swingup", "pendulum-swingup", "cheetah-run", "walker-walk", "reacher-easy",
          "reacher-hard",     "hopper-stand",     "hopper-hop",  "finger-spin"};
}

inline bool is_task_name(const std::string& task) {
  for (const auto& n : task_names())
    if (n == task) return true;
  return false;
}

// A fresh environment of `task` ("cheetah-run", or "dmc:cheetah-run"), named "dmc:<task>";
// std::invalid_argument naming the valid tasks otherwise.
inline AnyEnv make_env(std::string task, const DmcOptions& options = {}) {
  if (task.rfind("dmc:", 0) == 0) task = task.substr(4);
  const std::string name = "dmc:" + task;
  if (task == "cartpole-swingup") return AnyEnv(name, CartpoleSwingup(options));
  if (task == "pendulum-swingup") return AnyEnv(name, PendulumSwingup(options));
  if (task == "cheetah-run") return AnyEnv(name, CheetahRun(options));
  if (task == "walker-walk") return AnyEnv(name, WalkerWalk(options));
  if (task == "reacher-easy") return AnyEnv(name, ReacherEasy(options));
  if (task == "reacher-hard") return AnyEnv(name, ReacherHard(options));
  if (task == "hopper-stand") return AnyEnv(name, HopperStand(options));
  if (task == "hopper-hop") return AnyEnv(name, HopperHop(options));
  if (task == "finger-spin") return AnyEnv(name, FingerSpin(options));
  std::string valid;
  for (const auto& n : task_names()) valid += (valid.empty() ? "" : ", ") + n;
  throw std::invalid_argument("dmc::make_env: unknown task '" + task + "' (valid: " + valid + ")");
}

}  // namespace simba::dmc
