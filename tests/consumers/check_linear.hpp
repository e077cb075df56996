// Shared by the packaging consumers: a Linear forward pass on a known input, checked against the
// hand-computed result. Returns the number of mismatching entries (0 on success).
#pragma once

#include <cmath>
#include <cstdio>
#include <simba/nn.hpp>

inline int check_linear_forward() {
  simba::ParameterStore<double> store;
  simba::Linear<double> layer(store, "fc", 2, 3);
  store.allocate();
  // W = [1 2; 3 4; 5 6], b = [0.5, -1, 1.5].
  layer.weight() << 1, 2, 3, 4, 5, 6;
  layer.bias() << 0.5, -1, 1.5;

  simba::Matrix<double> x(2, 2);
  x << 1, -1,  //
      2, 0.5;
  const simba::Matrix<double>& y = layer.forward(x);

  simba::Matrix<double> expected(3, 2);
  expected << 5.5, 0.5,  //
      10, -2,            //
      18.5, -0.5;
  int mismatches = 0;
  if (y.rows() != 3 || y.cols() != 2) {
    std::printf("Linear forward returned shape %ldx%ld, expected 3x2\n",
                static_cast<long>(y.rows()), static_cast<long>(y.cols()));
    return 1;
  }
  for (simba::Index j = 0; j < 2; ++j) {
    for (simba::Index i = 0; i < 3; ++i) {
      if (std::abs(y(i, j) - expected(i, j)) > 1e-12) {
        std::printf("y(%ld, %ld) = %g, expected %g\n", static_cast<long>(i), static_cast<long>(j),
                    y(i, j), expected(i, j));
        ++mismatches;
      }
    }
  }
  return mismatches;
}
