// Built against the installed package (header-only, and once more in the compiled mode); returns
// non-zero when a check fails.
#include <cstdio>

#include "check_linear.hpp"
#include "check_pendulum.hpp"

int main() {
  const int mismatches = check_linear_forward();
  std::printf("find_package consumer: %d mismatches\n", mismatches);
  const int pendulum_rows_off = check_pendulum_against_gymnasium();
  return mismatches == 0 && pendulum_rows_off == 0 ? 0 : 1;
}
