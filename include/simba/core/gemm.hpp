// The three matrix products every layer is made of, behind one small interface.
//
// Every product of the networks goes through these functions (today: Linear's forward, weight
// gradient and input gradient). Two reasons:
//  - Compile cost. Eigen's GEMM kernels are most of what a file that includes a layer compiles.
//    Here they are instantiated once per scalar type, for exactly three operand layouts, instead
//    of once per expression type at every call site. In the compiled mode (link simba::compiled,
//    which defines SIMBA_COMPILED_LIBRARY) they are declared `extern template` below and built once
//    into the library, so a user's file compiles none of them.
//  - One place to choose a backend: EIGEN_USE_BLAS (SIMBA_USE_BLAS) reroutes the Eigen products
//    below to BLAS; SIMBA_USE_ONEDNN sends the float products to oneDNN's dnnl_sgemm
//    (simba/core/gemm_onednn.hpp), while double products stay on Eigen (oneDNN has no double
//    GEMM, and double is what the gradient checks use, where speed does not matter); there,
//    simba::gemm::set_bf16(true) (simba/core/gemm_bf16.hpp) opts in to bfloat16 inputs.
//
// Contract of each function: column-major operands given as a pointer, their rows and columns
// and their outer stride (distance between columns, >= rows); the output must not alias an
// input; shapes are the caller's responsibility (the layers check them at their public entry
// points). No allocation beyond what the backend's GEMM itself does (Eigen's or OpenBLAS's packing
// buffers, see the README's Limits; oneDNN's, see gemm_onednn.hpp).
#pragma once

#include <Eigen/Core>
#include <type_traits>

#include "simba/core/gemm_bf16.hpp"
#include "simba/core/gemm_onednn.hpp"
#include "simba/core/types.hpp"

namespace simba {
namespace gemm {

template <typename Scalar>
struct ConstOperand {
  const Scalar* data;
  Index rows, cols, stride;
};
template <typename Scalar>
struct Operand {
  Scalar* data;
  Index rows, cols, stride;
};

// Views of an Eigen matrix, block, Ref or Map with unit inner stride (every column-major dense
// object the layers use).
template <typename Derived>
ConstOperand<typename Derived::Scalar> view(const Eigen::DenseBase<Derived>& m) {
  return {m.derived().data(), m.rows(), m.cols(), m.derived().outerStride()};
}
template <typename Derived>
Operand<typename Derived::Scalar> mutable_view(Eigen::DenseBase<Derived>& m) {
  return {m.derived().data(), m.rows(), m.cols(), m.derived().outerStride()};
}
template <typename Derived>
Operand<typename Derived::Scalar> mutable_view(Eigen::DenseBase<Derived>&& m) {
  return {m.derived().data(), m.rows(), m.cols(), m.derived().outerStride()};
}

namespace detail {
template <typename Scalar>
using ConstMap = Eigen::Map<const Matrix<Scalar>, Eigen::Unaligned, Eigen::OuterStride<>>;
template <typename Scalar>
using Map = Eigen::Map<Matrix<Scalar>, Eigen::Unaligned, Eigen::OuterStride<>>;
template <typename Scalar>
ConstMap<Scalar> map(const ConstOperand<Scalar>& m) {
  return ConstMap<Scalar>(m.data, m.rows, m.cols, Eigen::OuterStride<>(m.stride));
}
template <typename Scalar>
Map<Scalar> map(const Operand<Scalar>& m) {
  return Map<Scalar>(m.data, m.rows, m.cols, Eigen::OuterStride<>(m.stride));
}
}  // namespace detail

// C = A B (A: m x k, B: k x n, C: m x n). Forward: Y = W X.
// Non-inline templates on purpose: an `extern template` of an inline function would still be
// instantiated for inlining, defeating the compiled mode.
template <typename Scalar>
void multiply(ConstOperand<Scalar> a, ConstOperand<Scalar> b, Operand<Scalar> c);
// C += A B^T (A: m x k, B: n x k, C: m x n). Weight gradient: dW += dY X^T.
template <typename Scalar>
void multiply_add_transposed_rhs(ConstOperand<Scalar> a, ConstOperand<Scalar> b, Operand<Scalar> c);
// C = A^T B (A: k x m, B: k x n, C: m x n). Input gradient: dX = W^T dY.
template <typename Scalar>
void multiply_transposed_lhs(ConstOperand<Scalar> a, ConstOperand<Scalar> b, Operand<Scalar> c);

// Whether a float product goes to oneDNN (false for double, and without SIMBA_USE_ONEDNN).
template <typename Scalar>
inline constexpr bool kUseOneDnn =
#ifdef SIMBA_USE_ONEDNN
    std::is_same_v<Scalar, float>;
#else
    false;
#endif

template <typename Scalar>
void multiply(ConstOperand<Scalar> a, ConstOperand<Scalar> b, Operand<Scalar> c) {
  if constexpr (kUseOneDnn<Scalar>) {
#ifdef SIMBA_USE_ONEDNN
    if (bf16_enabled())
      onednn::bf16::multiply(a.data, a.stride, b.data, b.stride, c.data, c.stride, c.rows, c.cols,
                             a.cols);
    else
      onednn::multiply(a.data, a.stride, b.data, b.stride, c.data, c.stride, c.rows, c.cols,
                       a.cols);
#endif
  } else {
    auto out = detail::map(c);
    out.noalias() = detail::map(a) * detail::map(b);
  }
}
template <typename Scalar>
void multiply_add_transposed_rhs(ConstOperand<Scalar> a, ConstOperand<Scalar> b,
                                 Operand<Scalar> c) {
  if constexpr (kUseOneDnn<Scalar>) {
#ifdef SIMBA_USE_ONEDNN
    if (bf16_enabled())
      onednn::bf16::multiply_add_transposed_rhs(a.data, a.stride, b.data, b.stride, c.data,
                                                c.stride, c.rows, c.cols, a.cols);
    else
      onednn::multiply_add_transposed_rhs(a.data, a.stride, b.data, b.stride, c.data, c.stride,
                                          c.rows, c.cols, a.cols);
#endif
  } else {
    auto out = detail::map(c);
    out.noalias() += detail::map(a) * detail::map(b).transpose();
  }
}
template <typename Scalar>
void multiply_transposed_lhs(ConstOperand<Scalar> a, ConstOperand<Scalar> b, Operand<Scalar> c) {
  if constexpr (kUseOneDnn<Scalar>) {
#ifdef SIMBA_USE_ONEDNN
    if (bf16_enabled())
      onednn::bf16::multiply_transposed_lhs(a.data, a.stride, b.data, b.stride, c.data, c.stride,
                                            c.rows, c.cols, a.rows);
    else
      onednn::multiply_transposed_lhs(a.data, a.stride, b.data, b.stride, c.data, c.stride, c.rows,
                                      c.cols, a.rows);
#endif
  } else {
    auto out = detail::map(c);
    out.noalias() = detail::map(a).transpose() * detail::map(b);
  }
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into the simba::compiled library (src/instantiate.hpp).
extern template void multiply<float>(ConstOperand<float>, ConstOperand<float>, Operand<float>);
extern template void multiply<double>(ConstOperand<double>, ConstOperand<double>, Operand<double>);
extern template void multiply_add_transposed_rhs<float>(ConstOperand<float>, ConstOperand<float>,
                                                        Operand<float>);
extern template void multiply_add_transposed_rhs<double>(ConstOperand<double>, ConstOperand<double>,
                                                         Operand<double>);
extern template void multiply_transposed_lhs<float>(ConstOperand<float>, ConstOperand<float>,
                                                    Operand<float>);
extern template void multiply_transposed_lhs<double>(ConstOperand<double>, ConstOperand<double>,
                                                     Operand<double>);
#endif

}  // namespace gemm
}  // namespace simba
