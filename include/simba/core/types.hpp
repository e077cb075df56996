// Basic types shared by every simba header.
#pragma once

#include <Eigen/Core>

namespace simba {

using Index = Eigen::Index;

// Data flows as column-major matrices of shape features x batch: one column per sample.
template <typename Scalar>
using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
template <typename Scalar>
using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
template <typename Scalar>
using RowVector = Eigen::Matrix<Scalar, 1, Eigen::Dynamic>;

// Read-only view of a matrix argument: accepts a Matrix, a column or row block of one, or a Map
// without a copy.
template <typename Scalar>
using ConstMatrixRef = Eigen::Ref<const Matrix<Scalar>>;

template <typename Scalar>
using MatrixMap = Eigen::Map<Matrix<Scalar>>;
template <typename Scalar>
using ConstMatrixMap = Eigen::Map<const Matrix<Scalar>>;
template <typename Scalar>
using VectorMap = Eigen::Map<Vector<Scalar>>;
template <typename Scalar>
using ConstVectorMap = Eigen::Map<const Vector<Scalar>>;

// What a backward pass computes. kInputOnly leaves the parameter gradients untouched: SAC's actor
// loss flows through the critic into the action without changing the critic's gradients.
enum class GradMode { kParamsAndInput, kInputOnly };

}  // namespace simba
