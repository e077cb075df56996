// The explicit instantiations of the compiled mode (simba::compiled) for one scalar type
// SIMBA_INSTANTIATE_SCALAR: everything the headers declare `extern template` when
// SIMBA_COMPILED_LIBRARY is defined. One file per scalar type (compiled_float.cpp,
// compiled_double.cpp), so that the two build in parallel.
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

#ifndef SIMBA_INSTANTIATE_SCALAR
#error "define SIMBA_INSTANTIATE_SCALAR before including src/instantiate.hpp"
#endif

namespace simba {
namespace gemm {
using S = SIMBA_INSTANTIATE_SCALAR;
template void multiply<S>(ConstOperand<S>, ConstOperand<S>, Operand<S>);
template void multiply_add_transposed_rhs<S>(ConstOperand<S>, ConstOperand<S>, Operand<S>);
template void multiply_transposed_lhs<S>(ConstOperand<S>, ConstOperand<S>, Operand<S>);
}  // namespace gemm

template class Linear<SIMBA_INSTANTIATE_SCALAR>;
template class ReLU<SIMBA_INSTANTIATE_SCALAR>;
template class LayerNorm<SIMBA_INSTANTIATE_SCALAR>;
template class RunningNorm<SIMBA_INSTANTIATE_SCALAR>;
template class ResidualBlock<SIMBA_INSTANTIATE_SCALAR>;
template class SimbaEncoder<SIMBA_INSTANTIATE_SCALAR>;
template class MlpEncoder<SIMBA_INSTANTIATE_SCALAR>;
template class ValueHead<SIMBA_INSTANTIATE_SCALAR>;
template class TanhGaussianHead<SIMBA_INSTANTIATE_SCALAR>;
template class AdamW<SIMBA_INSTANTIATE_SCALAR>;

}  // namespace simba
