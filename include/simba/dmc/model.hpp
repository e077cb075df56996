// Finding and loading the DMC model files (share/simba/dmc/*.xml, simba's own MJCF written from
// the task definitions). A compiled mjModel is shared read-only between copies of an environment.
//
// Where a model file is looked for, first match wins:
//   1. the directory given to the environment's constructor (non-empty);
//   2. the environment variable SIMBA_DMC_MODEL_DIR (non-empty);
//   3. the compile definition SIMBA_DMC_MODEL_DIR, which simba::dmc sets: the source tree's
//      share/simba/dmc in a build tree, <prefix>/share/simba/dmc in an install.
// A file found nowhere throws std::runtime_error naming every path tried; one that MuJoCo refuses
// throws std::runtime_error with the path and MuJoCo's message.
#pragma once

#include <mujoco/mujoco.h>

#include <cstdlib>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace simba::dmc {

// The directories searched for model files, in order (see above).
inline std::vector<std::string> model_search_dirs(const std::string& explicit_dir = {}) {
  std::vector<std::string> dirs;
  if (!explicit_dir.empty()) dirs.push_back(explicit_dir);
  if (const char* env = std::getenv("SIMBA_DMC_MODEL_DIR"); env != nullptr && env[0] != '\0')
    dirs.emplace_back(env);
#ifdef SIMBA_DMC_MODEL_DIR
  dirs.emplace_back(SIMBA_DMC_MODEL_DIR);
#endif
  return dirs;
}

// The path of model file `file` (e.g. "cheetah.xml"): the first search directory that holds it.
inline std::string find_model_file(const std::string& file, const std::string& explicit_dir = {}) {
  const std::vector<std::string> dirs = model_search_dirs(explicit_dir);
  std::string tried;
  for (const std::string& dir : dirs) {
    const std::string path = dir + "/" + file;
    if (std::ifstream(path).good()) return path;
    tried += (tried.empty() ? "" : ", ") + path;
  }
  throw std::runtime_error("dmc: model file " + file + " not found; tried " +
                           (tried.empty()
                                ? std::string("nothing (no SIMBA_DMC_MODEL_DIR compile definition, "
                                              "environment variable or constructor argument)")
                                : tried));
}

using ModelPtr = std::shared_ptr<const mjModel>;

// Compiles the MJCF file at `path`; the model is freed with the last copy of the pointer.
inline std::shared_ptr<mjModel> load_model_file(const std::string& path) {
  char error[1000] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  if (m == nullptr)
    throw std::runtime_error("dmc: MuJoCo cannot load " + path + ": " + std::string(error));
  return std::shared_ptr<mjModel>(m, [](mjModel* p) { mj_deleteModel(p); });
}

// find_model_file + load_model_file.
inline std::shared_ptr<mjModel> load_model(const std::string& file,
                                           const std::string& explicit_dir = {}) {
  return load_model_file(find_model_file(file, explicit_dir));
}

// Index of the named object of type `type` (mjOBJ_BODY, mjOBJ_JOINT, ...); throws
// std::runtime_error naming it when the model has none (a model file that is not the task's).
inline int require_id(const mjModel* m, mjtObj type, const char* name) {
  const int id = mj_name2id(m, type, name);
  if (id < 0)
    throw std::runtime_error(std::string("dmc: the model has no ") + mju_type2Str(type) + " '" +
                             name + "'");
  return id;
}

}  // namespace simba::dmc
