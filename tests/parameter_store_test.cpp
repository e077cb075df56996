#include "simba/core/parameter_store.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

// Every member compiles for both scalar types.
template class simba::ParameterStore<float>;
template class simba::ParameterStore<double>;

namespace simba {
namespace {

void declare_net(ParameterStore<double>& store, Index hidden = 3) {
  store.declare("fc.weight", hidden, 2);
  store.declare("fc.bias", hidden, 1);
  store.declare("out.weight", 1, hidden);
}

TEST(ParameterStore, LayoutAndOffsets) {
  ParameterStore<double> store;
  EXPECT_EQ(store.declare("a", 3, 2), 0u);
  EXPECT_EQ(store.declare("b", 4, 1), 1u);
  EXPECT_EQ(store.declare("c", 2, 5), 2u);
  EXPECT_EQ(store.size(), 6 + 4 + 10);
  EXPECT_EQ(store.group(0).offset, 0);
  EXPECT_EQ(store.group(1).offset, 6);
  EXPECT_EQ(store.group(2).offset, 10);
  EXPECT_EQ(store.group(2).size(), 10);
  EXPECT_EQ(store.find("b"), 1u);
  EXPECT_THROW(store.find("missing"), std::out_of_range);
  EXPECT_FALSE(store.allocated());
  EXPECT_THROW(store.value(0), std::logic_error);
  store.allocate();
  EXPECT_TRUE(store.allocated());
  EXPECT_EQ(store.values().size(), 20);
  EXPECT_EQ(store.values().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(store.grads().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_THROW(store.declare("d", 1, 1), std::logic_error);
}

TEST(ParameterStore, MapsAliasTheFlatVectorsColumnMajor) {
  ParameterStore<double> store;
  store.declare("a", 3, 2);
  store.declare("b", 2, 2);
  store.allocate();
  store.value(1)(1, 0) = 7.0;  // offset 6 + row 1
  store.value(1)(0, 1) = 8.0;  // offset 6 + 2
  EXPECT_EQ(store.values()(7), 7.0);
  EXPECT_EQ(store.values()(8), 8.0);
  store.grad(0)(2, 1) = 5.0;
  EXPECT_EQ(store.grads()(5), 5.0);
  EXPECT_EQ(store.values()(5), 0.0);
  store.zero_grad();
  EXPECT_EQ(store.grads().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(store.values()(7), 7.0);
}

TEST(ParameterStore, RejectsBadDeclarations) {
  ParameterStore<double> store;
  store.declare("a", 1, 1);
  EXPECT_THROW(store.declare("a", 2, 2), std::invalid_argument);
  EXPECT_THROW(store.declare("b", -1, 2), std::invalid_argument);
}

TEST(ParameterStore, CopyAndPolyak) {
  ParameterStore<double> online, target;
  declare_net(online);
  declare_net(target);
  online.allocate();
  target.allocate();
  for (Index i = 0; i < online.size(); ++i) online.values()(i) = static_cast<double>(i + 1);
  EXPECT_TRUE(target.same_layout(online));
  target.copy_values_from(online);
  EXPECT_EQ(target.values(), online.values());

  const Eigen::VectorXd before = target.values();
  online.values() *= 3.0;
  target.polyak_update_from(online, 0.25);
  const Eigen::VectorXd expected = 0.75 * before + 0.25 * online.values();
  EXPECT_LT((target.values() - expected).cwiseAbs().maxCoeff(), 1e-12);
  target.polyak_update_from(online, 1.0);
  EXPECT_EQ(target.values(), online.values());
  target.values().setZero();
  target.polyak_update_from(online, 0.0);
  EXPECT_EQ(target.values().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_THROW(target.polyak_update_from(online, 1.5), std::invalid_argument);
  EXPECT_THROW(target.polyak_update_from(online, -0.1), std::invalid_argument);
}

TEST(ParameterStore, LayoutMismatchThrows) {
  ParameterStore<double> a, wider, renamed, shorter;
  declare_net(a);
  declare_net(wider, 4);
  renamed.declare("fc.weight", 3, 2);
  renamed.declare("fc.b", 3, 1);
  renamed.declare("out.weight", 1, 3);
  shorter.declare("fc.weight", 3, 2);
  for (auto* s : {&a, &wider, &renamed, &shorter}) s->allocate();
  for (auto* other : {&wider, &renamed, &shorter}) {
    EXPECT_FALSE(a.same_layout(*other));
    EXPECT_THROW(a.copy_values_from(*other), std::invalid_argument);
    EXPECT_THROW(a.polyak_update_from(*other, 0.5), std::invalid_argument);
  }
  ParameterStore<double> unallocated;
  declare_net(unallocated);
  EXPECT_THROW(a.copy_values_from(unallocated), std::logic_error);
}

}  // namespace
}  // namespace simba
