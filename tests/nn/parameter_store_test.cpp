#include "simba/core/parameter_store.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::ParameterStore<float>;
template class simba::ParameterStore<double>;

namespace simba {
namespace parameter_store_test {
namespace {

using testing::expect_invalid_argument;

// A store is a movable owner, never copied by accident; a Parameter view is move-only.
static_assert(!std::is_copy_constructible_v<ParameterStore<float>>);
static_assert(!std::is_copy_assignable_v<ParameterStore<float>>);
static_assert(std::is_nothrow_move_constructible_v<ParameterStore<float>>);
static_assert(std::is_nothrow_move_assignable_v<ParameterStore<float>>);
static_assert(!std::is_copy_constructible_v<Parameter<double>>);
static_assert(std::is_nothrow_move_constructible_v<Parameter<double>>);

constexpr Index kInt64Max = std::numeric_limits<std::int64_t>::max();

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

// Before the table moved to the heap, a store could not move at all (layers kept its address).
TEST(ParameterStore, MovingKeepsParameterViewsValid) {
  ParameterStore<double> store;
  declare_net(store);
  Parameter<double> out = store.parameter("out.bias", 1, 1);
  store.allocate();
  out.value()(0, 0) = 4.0;
  const double* data = store.values().data();

  ParameterStore<double> moved(std::move(store));
  EXPECT_EQ(moved.values().data(), data);  // the same storage, not a copy
  EXPECT_EQ(out.value().data(), moved.value(3).data());
  out.grad()(0, 0) = 2.0;
  EXPECT_EQ(moved.grads()(moved.size() - 1), 2.0);
  EXPECT_THROW(store.size(), std::logic_error);  // NOLINT(bugprone-use-after-move): moved-from

  ParameterStore<double> assigned;
  assigned = std::move(moved);
  EXPECT_EQ(out.value()(0, 0), 4.0);
  EXPECT_EQ(assigned.values().data(), data);
}

TEST(ParameterStore, CloneIsDeepAndIndependent) {
  ParameterStore<double> store;
  declare_net(store);
  store.allocate();
  for (Index i = 0; i < store.size(); ++i) store.values()(i) = static_cast<double>(i);
  store.grads().setConstant(0.5);
  ParameterStore<double> copy = store.clone();
  EXPECT_TRUE(copy.same_layout(store));
  EXPECT_EQ(copy.values(), store.values());
  EXPECT_EQ(copy.grads(), store.grads());
  EXPECT_NE(copy.values().data(), store.values().data());
  store.values()(0) = 100.0;
  store.grads()(1) = -1.0;
  EXPECT_EQ(copy.values()(0), 0.0);
  EXPECT_EQ(copy.grads()(1), 0.5);
}

// Issue 9: sizes near INT64_MAX overflowed `size_ += rows * cols` (signed overflow; UBSan) and
// 2^31-sized groups ended in std::bad_alloc. Both are refused by name before any arithmetic.
TEST(ParameterStore, RefusesSizesOverTheLimitNamingTheGroup) {
  const std::string limit = std::to_string(kMaxParameters);
  ParameterStore<double> store;
  expect_invalid_argument([&] { store.declare("huge", kInt64Max, kInt64Max); }, {"'huge'", limit});
  expect_invalid_argument([&] { store.declare("tall", kInt64Max, 1); }, {"'tall'", limit});
  expect_invalid_argument([&] { store.declare("wide", 1, kInt64Max); }, {"'wide'", limit});
  expect_invalid_argument([&] { store.declare("w", Index{1} << 31, 4); }, {"'w'", limit});
  expect_invalid_argument([&] { store.declare("sq", Index{1} << 32, Index{1} << 32); },
                          {"'sq'", limit});
  // The total counts: two groups that fit alone do not fit together.
  store.declare("half", Index{1} << 30, 1);
  store.declare("rest", (Index{1} << 30) - 1, 1);
  EXPECT_EQ(store.size(), kMaxParameters);
  expect_invalid_argument([&] { store.declare("one_more", 1, 1); }, {"'one_more'", limit});
  store.declare("empty", 0, kMaxParameters);  // zero elements still fit
  EXPECT_EQ(store.groups().size(), 3u);
  EXPECT_EQ(store.size(), kMaxParameters);
}

TEST(ParameterStore, CheckedSizeProductRefusesOverflow) {
  EXPECT_EQ(checked_size_product(46340, 46340, "t", "x"), 46340 * 46340);
  EXPECT_EQ(checked_size_product(0, kMaxParameters, "t", "x"), 0);
  expect_invalid_argument([] { checked_size_product(kInt64Max, 4, "Block 'b'", "width"); },
                          {"Block 'b'", "width", std::to_string(kMaxParameters)});
  expect_invalid_argument([] { checked_size_product(Index{1} << 31, 4, "b", "w"); }, {"limit"});
  expect_invalid_argument([] { checked_size_product(65536, 65536, "b", "w"); }, {"limit"});
  expect_invalid_argument([] { checked_size_product(-1, 4, "b", "w"); }, {"negative"});
}

}  // namespace
}  // namespace parameter_store_test
}  // namespace simba
