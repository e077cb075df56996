// Built against the installed package; returns non-zero when the Linear forward check fails.
#include <cstdio>

#include "check_linear.hpp"

int main() {
  const int mismatches = check_linear_forward();
  std::printf("find_package consumer: %d mismatches\n", mismatches);
  return mismatches == 0 ? 0 : 1;
}
