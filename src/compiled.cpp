// The compiled mode's library (simba::compiled): the explicit instantiations that headers declare
// `extern template` when SIMBA_COMPILED_LIBRARY is defined, built once here for float and double.
// Linking simba::compiled defines that macro for the user's files too, so they compile none of
// these (see the README's "Using simba in your code").
#include "simba/core/gemm.hpp"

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
}  // namespace simba
