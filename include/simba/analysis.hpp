// Umbrella header for the paper's analyses: the simplicity score (Eigen's FFT module) and the
// plasticity metrics (SVD).
// A test (simba_umbrella_includes_all_headers) fails when a header of these folders is missing.
#pragma once

#include "simba/analysis/plasticity.hpp"
#include "simba/analysis/simplicity.hpp"
