// simba::compiled: Eigen's SVD for the plasticity metrics (simba/analysis/plasticity.hpp), in a
// file of its own because it takes longer to compile than all the layers of one scalar type
// (about 30 s of CPU at -O3), so that it builds in parallel with them.
#include "simba/analysis/plasticity.hpp"

namespace simba {
namespace detail {
template Vector<double> singular_values_of<Matrix<double>>(const Matrix<double>&);
}  // namespace detail
}  // namespace simba
