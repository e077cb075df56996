// The compiled mode's library (simba::compiled): the explicit instantiations that headers declare
// `extern template` when SIMBA_COMPILED_LIBRARY is defined, built once here for float and double.
// Linking simba::compiled defines that macro for the user's files too, so they compile none of
// these (see the README's "Using simba in your code").
#include "simba/core/gemm.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/layers/residual_block.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/models/value_head.hpp"
#include "simba/optim/adamw.hpp"

namespace simba {
namespace gemm {

template void multiply<float>(ConstOperand<float>, ConstOperand<float>, Operand<float>);
template void multiply<double>(ConstOperand<double>, ConstOperand<double>, Operand<double>);
template void multiply_add_transposed_rhs<float>(ConstOperand<float>, ConstOperand<float>,
                                                 Operand<float>);
template void multiply_add_transposed_rhs<double>(ConstOperand<double>, ConstOperand<double>,
                                                  Operand<double>);
template void multiply_transposed_lhs<float>(ConstOperand<float>, ConstOperand<float>,
                                             Operand<float>);
template void multiply_transposed_lhs<double>(ConstOperand<double>, ConstOperand<double>,
                                              Operand<double>);

}  // namespace gemm

template class Linear<float>;
template class Linear<double>;
template class ReLU<float>;
template class ReLU<double>;
template class LayerNorm<float>;
template class LayerNorm<double>;
template class RunningNorm<float>;
template class RunningNorm<double>;
template class ResidualBlock<float>;
template class ResidualBlock<double>;
template class SimbaEncoder<float>;
template class SimbaEncoder<double>;
template class MlpEncoder<float>;
template class MlpEncoder<double>;
template class ValueHead<float>;
template class ValueHead<double>;
template class TanhGaussianHead<float>;
template class TanhGaussianHead<double>;
template class AdamW<float>;
template class AdamW<double>;
}  // namespace simba
