// Shared by the packaging consumers: Pendulum-v1 one step at a time against the recorded Gymnasium
// transitions (the "spec" rows of tests/data/pendulum_golden_public.csv, path in SIMBA_GOLDEN_CSV).
//
// The consumers build the way a user would, *without* -ffp-contract=off (and with -march=native
// where the compiler takes it, so FMA contraction is allowed and happens). The library's own tests
// require bit-exact equality, which holds only without contraction; here the contract for users'
// builds is checked instead: every value within 1e-12 relative (1e-12 absolute near zero) of the
// recording. Returns the number of rows outside it; prints how many were bit-exact.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <simba/envs.hpp>
#include <sstream>
#include <string>
#include <vector>

inline bool close_to(double value, double expected) {
  return std::abs(value - expected) <= 1e-12 * std::max(1.0, std::abs(expected));
}

inline int check_pendulum_against_gymnasium() {
  std::ifstream in(SIMBA_GOLDEN_CSV);
  if (!in) {
    std::printf("cannot open %s\n", SIMBA_GOLDEN_CSV);
    return 1;
  }
  std::string line;
  std::getline(in, line);
  std::map<std::string, std::size_t> column;
  {
    std::istringstream header(line);
    std::string name;
    for (std::size_t i = 0; std::getline(header, name, ','); ++i) column[name] = i;
  }
  int rows = 0, outside = 0, bit_exact = 0;
  simba::envs::Pendulum env;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::vector<std::string> f;
    for (std::string field; std::getline(fields, field, ',');) f.push_back(field);
    if (f.empty() || f[0] != "spec") continue;
    const auto at = [&](const char* name) {
      return std::strtod(f.at(column.at(name)).c_str(), nullptr);
    };
    env.set_state(simba::envs::PendulumState{at("theta"), at("thetadot")},
                  static_cast<int>(at("step")));
    const auto r = env.step_raw(at("action"));
    const Eigen::VectorXd& o = env.observation();
    const double got[] = {r.reward, env.state().theta, env.state().thetadot, o[0], o[1], o[2]};
    const double want[] = {at("reward"),       at("next_theta"),   at("next_thetadot"),
                           at("next_obs_cos"), at("next_obs_sin"), at("next_obs_thetadot")};
    bool ok = true, exact = true;
    for (int i = 0; i < 6; ++i) {
      ok = ok && close_to(got[i], want[i]);
      exact = exact && got[i] == want[i];
    }
    ++rows;
    outside += ok ? 0 : 1;
    bit_exact += exact ? 1 : 0;
  }
  std::printf("Pendulum against Gymnasium: %d rows, %d bit-exact, %d outside 1e-12\n", rows,
              bit_exact, outside);
  return rows == 0 ? 1 : outside;
}
