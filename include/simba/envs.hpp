// Umbrella header for the toy tasks (simba/rl/envs/): Pendulum-v1, MountainCarContinuous-v0, LQR
// with distractors and its policy report, 16 pendulums, the 16-link reacher, and the environment
// concept. They depend on the core only.
// A test (simba_umbrella_includes_all_headers) fails when a header of these folders is missing.
#pragma once

#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"
#include "simba/rl/envs/lqr_distractor.hpp"
#include "simba/rl/envs/lqr_policy_report.hpp"
#include "simba/rl/envs/mountain_car_continuous.hpp"
#include "simba/rl/envs/multi_pendulum.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/envs/reacher_n.hpp"
