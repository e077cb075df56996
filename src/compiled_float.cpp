// simba::compiled, float: see instantiate.hpp.
#define SIMBA_INSTANTIATE_SCALAR float
#include "instantiate.hpp"
