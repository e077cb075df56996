// The paper's MLP baseline encoder (REFERENCE.md section 1).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/models/encoder.hpp"

namespace simba {

// layers x (Linear -> ReLU): input_dim -> hidden -> ... -> hidden, no LayerNorm, no skip path.
//   Parameters: `<name>.fc0.*`, `<name>.fc1.*`, ... (orthogonal, gain sqrt(2); biases 0).
//   forward(X: input_dim x B) -> Z: hidden x B; backward(dZ: hidden x B) -> dX: input_dim x B.
template <typename Scalar>
class MlpEncoder final : public Encoder<Scalar> {
 public:
  MlpEncoder(ParameterStore<Scalar>& store, const std::string& name, Index input_dim, Index hidden,
             Index layers)
      : name_(name), label_("MlpEncoder '" + name + "'") {
    require(layers > 0, label_, "the number of layers must be positive");
    linears_.reserve(static_cast<std::size_t>(layers));
    relus_.reserve(static_cast<std::size_t>(layers));
    for (Index l = 0; l < layers; ++l) {
      linears_.emplace_back(store, name + ".fc" + std::to_string(l), l == 0 ? input_dim : hidden,
                            hidden, Init::orthogonal(std::sqrt(2.0)));
      relus_.emplace_back(hidden, name + ".relu" + std::to_string(l));
    }
  }

  Index input_dim() const override { return linears_.front().input_dim(); }
  Index output_dim() const override { return linears_.back().output_dim(); }
  Index num_layers() const { return static_cast<Index>(linears_.size()); }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) override {
    for (auto& linear : linears_) linear.reset_parameters(rng);
  }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) override {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    const Matrix<Scalar>* h = &relus_[0].forward(linears_[0].forward(x));
    for (std::size_t l = 1; l < linears_.size(); ++l)
      h = &relus_[l].forward(linears_[l].forward(*h));
    batch_ = x.cols();
    return *h;
  }

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const override {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    Matrix<Scalar> h = relus_[0].predict(linears_[0].predict(x));
    for (std::size_t l = 1; l < linears_.size(); ++l) h = relus_[l].predict(linears_[l].predict(h));
    return h;
  }

 private:
  const Matrix<Scalar>& backward_impl(const ConstMatrixRef<Scalar>& dy, GradMode mode) override {
    require_shape(label_, "output gradient", dy, output_dim(), batch_);
    const std::size_t last = linears_.size() - 1;
    const Matrix<Scalar>* g = &linears_[last].backward(relus_[last].backward(dy), mode);
    for (std::size_t l = last; l-- > 0;) g = &linears_[l].backward(relus_[l].backward(*g), mode);
    return *g;
  }

  std::string name_;
  std::string label_;
  std::vector<Linear<Scalar>> linears_;
  std::vector<ReLU<Scalar>> relus_;
  Index batch_ = 0;
};

}  // namespace simba
