// The three products of simba/core/gemm.hpp against a naive triple loop, for float and double, in
// whichever backend the build selects (Eigen, EIGEN_USE_BLAS, SIMBA_USE_ONEDNN for float): shapes
// from 1 x 1 to sizes that pack, odd sizes, k = 1 and k = 0, and operands that are blocks of a
// larger matrix (outer stride > rows), for the inputs and for the output.
#include "simba/core/gemm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace simba {
namespace gemm_test {
namespace {

struct Shape {
  Index m, n, k;
};

const std::vector<Shape> kShapes = {
    {1, 1, 1},   {1, 1, 7}, {3, 5, 1},     {1, 9, 4},     {9, 1, 4},      {7, 3, 11},
    {17, 9, 33}, {4, 6, 0}, {64, 100, 64}, {91, 37, 130}, {130, 70, 257},
};

// A matrix with random entries in [-1, 1], and `pad` extra rows and columns around it, so that
// block() is an operand whose outer stride exceeds its rows (pad 0: a plain matrix).
template <typename Scalar>
struct Padded {
  Matrix<Scalar> storage;
  Index pad, rows, cols;
  Padded(Index r, Index c, Index p, std::mt19937& rng) : pad(p), rows(r), cols(c) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    storage.resize(r + 2 * p, c + 2 * p);
    for (Index j = 0; j < storage.cols(); ++j)
      for (Index i = 0; i < storage.rows(); ++i) storage(i, j) = static_cast<Scalar>(u(rng));
  }
  auto block() { return storage.block(pad, pad, rows, cols); }
  Scalar operator()(Index i, Index j) const { return storage(pad + i, pad + j); }
};

enum class Op { kMultiply, kAddTransposedRhs, kTransposedLhs };

std::string name(Op op) {
  switch (op) {
    case Op::kMultiply:
      return "multiply";
    case Op::kAddTransposedRhs:
      return "multiply_add_transposed_rhs";
    case Op::kTransposedLhs:
      return "multiply_transposed_lhs";
  }
  return "?";
}

// Runs one product and compares every entry with a long double triple loop. The bound is the
// classic one for a dot product of length k in precision eps: |error| <= k eps sum |a||b| (plus
// |c| for the accumulation), with a factor 2 of headroom and an absolute floor for k = 0.
template <typename Scalar>
void check(Op op, Shape s, Index pad) {
  SCOPED_TRACE(name(op) + " m=" + std::to_string(s.m) + " n=" + std::to_string(s.n) +
               " k=" + std::to_string(s.k) + " pad=" + std::to_string(pad));
  std::mt19937 rng(static_cast<unsigned>(s.m * 10007 + s.n * 101 + s.k + pad));
  const bool ta = op == Op::kTransposedLhs, tb = op == Op::kAddTransposedRhs;
  Padded<Scalar> a(ta ? s.k : s.m, ta ? s.m : s.k, pad, rng);
  Padded<Scalar> b(tb ? s.n : s.k, tb ? s.k : s.n, pad, rng);
  Padded<Scalar> c(s.m, s.n, pad, rng);
  const Matrix<Scalar> c_before = c.storage;
  if (op != Op::kAddTransposedRhs) {
    // An assignment must not read C: NaN there must not show through.
    c.block().setConstant(std::numeric_limits<Scalar>::quiet_NaN());
  }
  auto c_block = c.block();
  switch (op) {
    case Op::kMultiply:
      gemm::multiply<Scalar>(gemm::view(a.block()), gemm::view(b.block()),
                             gemm::mutable_view(c_block));
      break;
    case Op::kAddTransposedRhs:
      gemm::multiply_add_transposed_rhs<Scalar>(gemm::view(a.block()), gemm::view(b.block()),
                                                gemm::mutable_view(c_block));
      break;
    case Op::kTransposedLhs:
      gemm::multiply_transposed_lhs<Scalar>(gemm::view(a.block()), gemm::view(b.block()),
                                            gemm::mutable_view(c_block));
      break;
  }
  const long double eps = std::numeric_limits<Scalar>::epsilon();
  for (Index j = 0; j < s.n; ++j) {
    for (Index i = 0; i < s.m; ++i) {
      long double sum = 0, magnitude = 0;
      for (Index p = 0; p < s.k; ++p) {
        const long double x = ta ? a(p, i) : a(i, p);
        const long double y = tb ? b(j, p) : b(p, j);
        sum += x * y;
        magnitude += std::fabs(x * y);
      }
      if (op == Op::kAddTransposedRhs) {
        const long double c0 = c_before(pad + i, pad + j);
        sum += c0;
        magnitude += std::fabs(c0);
      }
      const long double bound = 2 * (s.k + 1) * eps * magnitude + 1e-30L;
      const long double got = c(i, j);
      ASSERT_LE(std::fabs(got - sum), bound)
          << "at (" << i << ", " << j << "): got " << got << ", expected " << sum;
    }
  }
  // The padding around C is untouched.
  for (Index j = 0; j < c.storage.cols(); ++j)
    for (Index i = 0; i < c.storage.rows(); ++i) {
      const bool inside = i >= pad && i < pad + s.m && j >= pad && j < pad + s.n;
      if (!inside) {
        ASSERT_EQ(c.storage(i, j), c_before(i, j)) << "padding at " << i << ", " << j;
      }
    }
}

template <typename Scalar>
void check_all(Op op) {
  for (const Shape& s : kShapes)
    for (Index pad : {0, 3}) check<Scalar>(op, s, pad);
}

TEST(Gemm, MultiplyFloat) { check_all<float>(Op::kMultiply); }
TEST(Gemm, MultiplyDouble) { check_all<double>(Op::kMultiply); }
TEST(Gemm, MultiplyAddTransposedRhsFloat) { check_all<float>(Op::kAddTransposedRhs); }
TEST(Gemm, MultiplyAddTransposedRhsDouble) { check_all<double>(Op::kAddTransposedRhs); }
TEST(Gemm, MultiplyTransposedLhsFloat) { check_all<float>(Op::kTransposedLhs); }
TEST(Gemm, MultiplyTransposedLhsDouble) { check_all<double>(Op::kTransposedLhs); }

}  // namespace
}  // namespace gemm_test
}  // namespace simba
