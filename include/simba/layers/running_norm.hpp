// RSNorm: observation normalisation by running statistics (docs/conventions.md#rsnorm).
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

// Per-feature running mean and (biased) variance of everything passed to update(), and the
// normalisation (x - mean) / sqrt(var + eps) with those statistics, without clipping.
//   No trainable parameters and no ParameterStore: the statistics change only through update(),
//   set_statistics() and reset(). They are kept in double whatever Scalar is; they start at mean 0,
//   var 1, count 1e-4 (a tiny prior, so the first update is well defined).
//   update(batch: dim x B) folds a batch in with the batched Chan/Welford rule; with B = 1 this is
//   the paper's per-sample recurrence (eq. 3-4) with t = count.
//   forward(X: dim x B) -> normalised X (training path, kept in a buffer); predict(X) const -> a
//   new matrix; denormalize(Y) const is the inverse map. backward(dY) -> dY / sqrt(var + eps) per
//   row: the statistics are constants of the network, so there are no parameter gradients.
// Meets the layer shape (layers/layer.hpp); reset_parameters() leaves the statistics alone (they
// are not parameters; reset() restarts them). Holds no view of a store: a copy is a deep copy.
template <typename Scalar>
class RunningNorm {
 public:
  using scalar_type = Scalar;
  static constexpr double kInitialCount = 1e-4;

  RunningNorm(std::string name, Index dim, double eps = 1e-8)
      : name_(std::move(name)), label_("RunningNorm '" + name_ + "'"), dim_(dim), eps_(eps) {
    require(dim > 0, label_, "dimension must be positive");
    require(eps >= 0 && std::isfinite(eps), label_, "eps must be non-negative and finite");
    batch_mean_.resize(dim);
    batch_m2_.resize(dim);
    next_mean_.resize(dim);
    next_var_.resize(dim);
    reset();
  }
  // The layer shape's constructor; declares nothing.
  RunningNorm(ParameterStore<Scalar>& /*store*/, std::string name, Index dim, double eps = 1e-8)
      : RunningNorm(std::move(name), dim, eps) {}

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  const std::string& name() const { return name_; }
  double eps() const { return eps_; }

  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& var() const { return var_; }
  double count() const { return count_; }

  // No trainable parameters: draws nothing and keeps the statistics.
  void reset_parameters(Rng& /*rng*/) {}

  // Back to mean 0, var 1, count 1e-4.
  void reset();

  // Replaces the statistics (checkpoint loading). Throws std::invalid_argument unless both vectors
  // have dim entries, all finite, var >= 0 and count is finite and positive; nothing changes then.
  void set_statistics(const Eigen::VectorXd& mean, const Eigen::VectorXd& var, double count);

  // Folds the columns of `batch` into the statistics:
  //   delta = mean_b - mean; tot = count + B; mean += delta * B / tot;
  //   var = (var * count + var_b * B + delta^2 * count * B / tot) / tot; count = tot,
  // with var_b the biased batch variance. An empty batch changes nothing. Throws
  // std::invalid_argument for a wrong row count and std::domain_error for a NaN or infinite value
  // (naming the row and column of the first one, in column order) or for a finite batch that would
  // make a mean or a variance non-finite (e.g. 1e200 in double, whose square overflows; naming the
  // row); the statistics are then left unchanged.
  void update(const ConstMatrixRef<Scalar>& batch);

  // Throws exactly what update(batch) would throw, and changes no statistics (it works in the
  // layer's update scratch): for a caller that must know before committing other state that a
  // later update(batch) will not throw.
  void check_update(const ConstMatrixRef<Scalar>& batch);

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x);

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const;

  // predict's result in a buffer owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x);

  // The inverse map: y * sqrt(var + eps) + mean.
  Matrix<Scalar> denormalize(const ConstMatrixRef<Scalar>& y) const;

  // dX = dY / sqrt(var + eps); accepts any batch size (nothing from forward is needed).
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode /*mode*/ = GradMode::kParamsAndInput);

 private:
  // The layer's maths, shared by forward and predict: y = (x - mean) / sqrt(var + eps).
  void normalize(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y) const;

  // The statistics update(batch) makes, into next_mean_ and next_var_, or update's exception.
  // Returns false for an empty batch (nothing to fold in).
  bool prepare(const ConstMatrixRef<Scalar>& batch);

  // The normalisation's shift and 1/std in Scalar, recomputed whenever the statistics change.
  void refresh();

  std::string name_;
  std::string label_;
  Index dim_;
  double eps_;
  Eigen::VectorXd mean_, var_;
  double count_ = kInitialCount;
  Eigen::VectorXd batch_mean_, batch_m2_, next_mean_, next_var_;  // update() scratch, sized once
  Vector<Scalar> shift_, inv_std_;
  Matrix<Scalar> output_, input_grad_, inference_;
};

template <typename Scalar>
void RunningNorm<Scalar>::reset() {
  mean_ = Eigen::VectorXd::Zero(dim_);
  var_ = Eigen::VectorXd::Ones(dim_);
  count_ = kInitialCount;
  refresh();
}

template <typename Scalar>
void RunningNorm<Scalar>::set_statistics(const Eigen::VectorXd& mean, const Eigen::VectorXd& var,
                                         double count) {
  require_shape(label_, "mean", mean, dim_, 1);
  require_shape(label_, "var", var, dim_, 1);
  require(mean.allFinite(), label_, "mean must be finite");
  require(var.allFinite() && (var.array() >= 0.0).all(), label_,
          "var must be finite and non-negative");
  require(std::isfinite(count) && count > 0.0, label_, "count must be finite and positive");
  mean_ = mean;
  var_ = var;
  count_ = count;
  refresh();
}

template <typename Scalar>
bool RunningNorm<Scalar>::prepare(const ConstMatrixRef<Scalar>& batch) {
  require_shape(label_, "batch", batch, dim_, kAnyDim);
  const Index b = batch.cols();
  for (Index j = 0; j < b; ++j)
    for (Index i = 0; i < dim_; ++i)
      if (!std::isfinite(batch(i, j)))
        throw std::domain_error(label_ + ": non-finite value " + std::to_string(batch(i, j)) +
                                " at row " + std::to_string(i) + ", column " + std::to_string(j) +
                                " of the batch; statistics unchanged");
  if (b == 0) return false;

  batch_mean_.setZero();
  for (Index j = 0; j < b; ++j) batch_mean_ += batch.col(j).template cast<double>();
  batch_mean_ /= static_cast<double>(b);
  batch_m2_.setZero();
  for (Index j = 0; j < b; ++j)
    batch_m2_ += (batch.col(j).template cast<double>() - batch_mean_).cwiseAbs2();

  const double nb = static_cast<double>(b);
  const double total = count_ + nb;
  batch_mean_ -= mean_;  // now delta
  next_mean_ = mean_ + batch_mean_ * (nb / total);
  next_var_ = (var_ * count_ + batch_m2_ + batch_mean_.cwiseAbs2() * (count_ * nb / total)) / total;
  if (next_mean_.allFinite() && next_var_.allFinite()) return true;
  for (Index i = 0; i < dim_; ++i) {
    const bool mean_bad = !std::isfinite(next_mean_(i));
    if (!mean_bad && std::isfinite(next_var_(i))) continue;
    double reach = 0;
    for (Index j = 0; j < b; ++j)
      reach = std::max(reach, std::abs(static_cast<double>(batch(i, j))));
    throw std::domain_error(label_ + ": the batch would make the " +
                            (mean_bad ? "mean" : "variance") + " of row " + std::to_string(i) +
                            " non-finite (" +
                            number_string(mean_bad ? next_mean_(i) : next_var_(i)) +
                            "; the batch's values in that row reach " + number_string(reach) +
                            "); statistics unchanged");
  }
  return true;
}

template <typename Scalar>
void RunningNorm<Scalar>::update(const ConstMatrixRef<Scalar>& batch) {
  if (!prepare(batch)) return;
  mean_.swap(next_mean_);
  var_.swap(next_var_);
  count_ += static_cast<double>(batch.cols());
  refresh();
}

template <typename Scalar>
void RunningNorm<Scalar>::check_update(const ConstMatrixRef<Scalar>& batch) {
  static_cast<void>(prepare(batch));
}

template <typename Scalar>
const Matrix<Scalar>& RunningNorm<Scalar>::forward(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, dim_, kAnyDim);
  normalize(x, output_);
  return output_;
}

template <typename Scalar>
Matrix<Scalar> RunningNorm<Scalar>::predict(const ConstMatrixRef<Scalar>& x) const {
  require_shape(label_, "input", x, dim_, kAnyDim);
  Matrix<Scalar> y;
  normalize(x, y);
  return y;
}

template <typename Scalar>
const Matrix<Scalar>& RunningNorm<Scalar>::infer(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, dim_, kAnyDim);
  normalize(x, inference_);
  return inference_;
}

template <typename Scalar>
Matrix<Scalar> RunningNorm<Scalar>::denormalize(const ConstMatrixRef<Scalar>& y) const {
  require_shape(label_, "normalised input", y, dim_, kAnyDim);
  const Eigen::ArrayXd std_dev = (var_.array() + eps_).sqrt();
  return ((y.template cast<double>().array().colwise() * std_dev).colwise() + mean_.array())
      .matrix()
      .template cast<Scalar>();
}

template <typename Scalar>
const Matrix<Scalar>& RunningNorm<Scalar>::backward(const ConstMatrixRef<Scalar>& dy,
                                                    GradMode /*mode*/) {
  require_shape(label_, "output gradient", dy, dim_, kAnyDim);
  input_grad_.resize(dim_, dy.cols());
  input_grad_.array() = dy.array().colwise() * inv_std_.array();
  return input_grad_;
}

template <typename Scalar>
void RunningNorm<Scalar>::normalize(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y) const {
  y.resize(dim_, x.cols());
  y.array() = (x.array().colwise() - shift_.array()).colwise() * inv_std_.array();
}

template <typename Scalar>
void RunningNorm<Scalar>::refresh() {
  shift_ = mean_.cast<Scalar>();
  inv_std_ = (var_.array() + eps_).rsqrt().matrix().template cast<Scalar>();
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class RunningNorm<float>;
extern template class RunningNorm<double>;
#endif

static_assert(is_layer_v<RunningNorm<float>> && is_layer_v<RunningNorm<double>>);

}  // namespace simba
