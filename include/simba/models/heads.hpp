// Both output heads: ValueHead (critic) and TanhGaussianHead (actor).
#pragma once

#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/models/value_head.hpp"
