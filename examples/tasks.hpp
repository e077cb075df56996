// The tasks simba_sac trains on: the library's toy tasks (rl/env_registry.hpp) and, in a build
// with MuJoCo, the DeepMind Control tasks as "dmc:<task>" (include/simba/dmc/registry.hpp).
// SIMBA_EXAMPLES_WITH_DMC is defined where the program links simba::dmc (examples/CMakeLists.txt).
// Without it a "dmc:" name is refused with a message saying that the build has no MuJoCo.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "simba/rl/env_registry.hpp"
#ifdef SIMBA_EXAMPLES_WITH_DMC
#include "simba/dmc/registry.hpp"
#endif

namespace simba_examples {

inline constexpr const char* kDmcPrefix = "dmc:";

inline bool is_dmc_name(const std::string& name) { return name.rfind(kDmcPrefix, 0) == 0; }

inline bool have_dmc() {
#ifdef SIMBA_EXAMPLES_WITH_DMC
  return true;
#else
  return false;
#endif
}

inline std::string no_mujoco_message(const std::string& name) {
  return "'" + name +
         "' is a DeepMind Control task, and this build has no MuJoCo: install libmujoco-dev "
         "(apt-get install libmujoco-dev) and configure again (the DMC tasks build where CMake "
         "finds MuJoCo)";
}

// Every name make_task_env accepts in this build.
inline std::vector<std::string> task_names() {
  std::vector<std::string> names = simba::env_names();
#ifdef SIMBA_EXAMPLES_WITH_DMC
  for (const auto& t : simba::dmc::task_names()) names.push_back(kDmcPrefix + t);
#endif
  return names;
}

// Empty when `name` is a task of this build; otherwise why not.
inline std::string task_name_problem(const std::string& name) {
  if (is_dmc_name(name) && !have_dmc()) return no_mujoco_message(name);
  for (const auto& n : task_names())
    if (n == name) return {};
  std::string valid;
  for (const auto& n : task_names()) valid += (valid.empty() ? "" : ", ") + n;
  return "unknown environment '" + name + "' (valid: " + valid +
         (have_dmc() ? ")" : "; dmc:<task> needs MuJoCo)");
}

// A fresh environment by name; std::invalid_argument with task_name_problem's text otherwise.
inline simba::AnyEnv make_task_env(const std::string& name) {
  const std::string problem = task_name_problem(name);
  if (!problem.empty()) throw std::invalid_argument(problem);
#ifdef SIMBA_EXAMPLES_WITH_DMC
  if (is_dmc_name(name)) return simba::dmc::make_env(name);
#endif
  return simba::make_env(name);
}

}  // namespace simba_examples
