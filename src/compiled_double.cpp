// simba::compiled, double: see instantiate.hpp.
#define SIMBA_INSTANTIATE_SCALAR double
#include "instantiate.hpp"
