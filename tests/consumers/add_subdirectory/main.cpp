// Built with simba as a subdirectory; returns non-zero when a check fails.
#include <cstdio>

#include "check_linear.hpp"

int consumer_function_with_a_warning();

int main() {
  const int mismatches = check_linear_forward();
  std::printf("add_subdirectory consumer: %d mismatches\n", mismatches);
  return mismatches == 0 && consumer_function_with_a_warning() == 1 ? 0 : 1;
}
