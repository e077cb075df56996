// ReplayBuffer: ring semantics, sampling, checks on input, checkpoint restore, no allocation.

#include "support/eigen_allocation_check.hpp"  // first: it configures Eigen
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/rl/replay_buffer.hpp"

namespace simba {
namespace replay_buffer_test {
namespace {

using simba_test::count_eigen_allocations;

using Buffer = ReplayBuffer<float>;

// Transition number i, recognisable in every field: obs = (i, i + 0.5, i + 0.25),
// action = (-i, 2i), reward = 10 i, next_obs = obs + 1, terminated on multiples of 3, truncated on
// multiples of 5.
void add_numbered(Buffer& buffer, int i) {
  const double x = i;
  const Eigen::Vector3d obs(x, x + 0.5, x + 0.25);
  buffer.add(obs, Eigen::Vector2d(-x, 2.0 * x), 10.0 * x, (obs.array() + 1.0).matrix(), i % 3 == 0,
             i % 5 == 0);
}

// Checks that column b of the batch is one whole numbered transition and returns its number.
int check_numbered_column(const Buffer::Batch& batch, Index b) {
  const float i = batch.obs(0, b);
  EXPECT_EQ(batch.obs(1, b), i + 0.5f);
  EXPECT_EQ(batch.obs(2, b), i + 0.25f);
  EXPECT_EQ(batch.action(0, b), -i);
  EXPECT_EQ(batch.action(1, b), 2.0f * i);
  EXPECT_EQ(batch.reward[b], 10.0f * i);
  EXPECT_EQ(batch.next_obs(0, b), i + 1.0f);
  EXPECT_EQ(batch.next_obs(1, b), i + 1.5f);
  const int n = static_cast<int>(i);
  EXPECT_EQ(batch.terminated[b], n % 3 == 0 ? 1.0f : 0.0f);
  EXPECT_EQ(batch.truncated[b], n % 5 == 0 ? 1.0f : 0.0f);
  return n;
}

TEST(ReplayBuffer, SizeGrowsToCapacityAndPositionWraps) {
  Buffer buffer(4, 3, 2);
  EXPECT_EQ(buffer.capacity(), 4);
  EXPECT_EQ(buffer.obs_dim(), 3);
  EXPECT_EQ(buffer.act_dim(), 2);
  EXPECT_TRUE(buffer.empty());
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(buffer.position(), i % 4);
    add_numbered(buffer, i);
    EXPECT_EQ(buffer.size(), std::min(i + 1, 4));
  }
  buffer.clear();
  EXPECT_EQ(buffer.size(), 0);
  EXPECT_EQ(buffer.position(), 0);
}

TEST(ReplayBuffer, WrapAroundKeepsTheNewestCapacityTransitions) {
  Buffer buffer(5, 3, 2);
  for (int i = 0; i < 12; ++i) add_numbered(buffer, i);
  // Slot i % 5 holds transition i: slots 0..4 hold 10, 11, 7, 8, 9.
  const std::vector<float> expected = {10, 11, 7, 8, 9};
  for (Index s = 0; s < 5; ++s) EXPECT_EQ(buffer.observations()(0, s), expected[s]);
  Buffer::Batch batch;
  Rng rng(1);
  buffer.sample(2000, rng, batch);
  std::set<int> seen;
  for (Index b = 0; b < batch.size(); ++b) seen.insert(check_numbered_column(batch, b));
  EXPECT_EQ(seen, (std::set<int>{7, 8, 9, 10, 11}));
}

TEST(ReplayBuffer, SamplingIsUniformOverStoredTransitions) {
  Buffer buffer(20, 3, 2);
  for (int i = 0; i < 10; ++i) add_numbered(buffer, i);  // half full: only 0..9 may appear
  Buffer::Batch batch;
  Rng rng(2);
  const int draws = 100000;
  std::vector<int> counts(10, 0);
  for (int k = 0; k < draws / 1000; ++k) {
    buffer.sample(1000, rng, batch);
    for (Index b = 0; b < batch.size(); ++b) {
      const int n = static_cast<int>(batch.obs(0, b));
      ASSERT_GE(n, 0);
      ASSERT_LT(n, 10);
      ++counts[n];
    }
  }
  // Chi-square with 9 degrees of freedom: P(X > 33.7) = 1e-4.
  double chi2 = 0.0;
  for (int c : counts) chi2 += (c - draws / 10.0) * (c - draws / 10.0) / (draws / 10.0);
  EXPECT_LT(chi2, 33.7);
}

TEST(ReplayBuffer, SamplingIsDeterministicBySeed) {
  Buffer buffer(50, 3, 2);
  for (int i = 0; i < 50; ++i) add_numbered(buffer, i);
  Buffer::Batch a, b, c;
  Rng rng_a(7), rng_b(7), rng_c(8);
  buffer.sample(64, rng_a, a);
  buffer.sample(64, rng_b, b);
  buffer.sample(64, rng_c, c);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(a.reward, b.reward);
  EXPECT_NE(a.obs, c.obs);
}

TEST(ReplayBuffer, BatchIsResizedOnlyWhenTheBatchSizeChanges) {
  Buffer buffer(8, 3, 2);
  for (int i = 0; i < 8; ++i) add_numbered(buffer, i);
  Buffer::Batch batch;
  Rng rng(3);
  buffer.sample(16, rng, batch);
  EXPECT_EQ(batch.obs.rows(), 3);
  EXPECT_EQ(batch.obs.cols(), 16);
  EXPECT_EQ(batch.action.rows(), 2);
  EXPECT_EQ(batch.next_obs.cols(), 16);
  EXPECT_EQ(batch.terminated.cols(), 16);
  EXPECT_EQ(batch.size(), 16);
  const float* obs_data = batch.obs.data();
  const float* reward_data = batch.reward.data();
  const int allocations = count_eigen_allocations([&] {
    for (int k = 0; k < 10; ++k) buffer.sample(16, rng, batch);
  });
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(batch.obs.data(), obs_data);
  EXPECT_EQ(batch.reward.data(), reward_data);
  buffer.sample(5, rng, batch);
  EXPECT_EQ(batch.obs.cols(), 5);
  EXPECT_EQ(batch.truncated.cols(), 5);
}

TEST(ReplayBuffer, AddDoesNotAllocate) {
  Buffer buffer(100, 3, 2);
  const Eigen::Vector3d obs(1.0, 2.0, 3.0);
  const Eigen::Vector2d action(0.5, -0.5);
  const Eigen::VectorXf obs_float = Eigen::VectorXf::Ones(3);
  const int allocations = count_eigen_allocations([&] {
    for (int k = 0; k < 300; ++k) buffer.add(obs, action, 1.0, obs, false, k % 7 == 0);
    buffer.add(obs_float, action.cast<float>(), 0.5, obs_float, true, false);
  });
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(buffer.size(), 100);
}

TEST(ReplayBuffer, RejectsWrongSizesAndNonFiniteValuesWithoutWriting) {
  Buffer buffer(4, 3, 2);
  const Eigen::Vector3d obs(1.0, 2.0, 3.0);
  const Eigen::Vector2d action(0.0, 0.0);
  EXPECT_THROW(buffer.add(Eigen::Vector2d(1.0, 2.0), action, 0.0, obs, false, false),
               std::invalid_argument);
  EXPECT_THROW(buffer.add(obs, Eigen::Vector3d::Zero(), 0.0, obs, false, false),
               std::invalid_argument);
  EXPECT_THROW(buffer.add(obs, action, 0.0, Eigen::Vector4d::Zero(), false, false),
               std::invalid_argument);
  EXPECT_THROW(buffer.add(obs.transpose(), action, 0.0, obs, false, false), std::invalid_argument);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(buffer.add(Eigen::Vector3d(1.0, nan, 3.0), action, 0.0, obs, false, false),
               std::domain_error);
  EXPECT_THROW(buffer.add(obs, Eigen::Vector2d(inf, 0.0), 0.0, obs, false, false),
               std::domain_error);
  EXPECT_THROW(buffer.add(obs, action, nan, obs, false, false), std::domain_error);
  EXPECT_THROW(buffer.add(obs, action, 0.0, Eigen::Vector3d(0.0, 0.0, -inf), false, false),
               std::domain_error);
  // Finite in double but not in float.
  EXPECT_THROW(buffer.add(obs, action, 1e300, obs, false, false), std::domain_error);
  EXPECT_THROW(buffer.add(Eigen::Vector3d(1e39, 0.0, 0.0), action, 0.0, obs, false, false),
               std::domain_error);
  EXPECT_EQ(buffer.size(), 0);
  EXPECT_EQ(buffer.position(), 0);
  // ... while a double buffer takes 1e300.
  ReplayBuffer<double> wide(2, 3, 2);
  wide.add(obs, action, 1e300, obs, false, false);
  EXPECT_EQ(wide.rewards()[0], 1e300);
}

TEST(ReplayBuffer, SampleRejectsAnEmptyBufferAndBadBatchSizes) {
  Buffer buffer(4, 3, 2);
  Buffer::Batch batch;
  Rng rng(1);
  EXPECT_THROW(buffer.sample(8, rng, batch), std::logic_error);
  add_numbered(buffer, 1);
  EXPECT_THROW(buffer.sample(0, rng, batch), std::invalid_argument);
  EXPECT_THROW(buffer.sample(-3, rng, batch), std::invalid_argument);
  buffer.sample(3, rng, batch);
  for (Index b = 0; b < 3; ++b) EXPECT_EQ(check_numbered_column(batch, b), 1);
  EXPECT_THROW(Buffer(0, 3, 2), std::invalid_argument);
  EXPECT_THROW(Buffer(4, 0, 2), std::invalid_argument);
}

// A checkpoint saves the storage, size and position; the restored buffer is indistinguishable.
TEST(ReplayBuffer, RestoreRoundTripIsExact) {
  for (int added : {3, 7, 13}) {  // partly full, full after wrapping, wrapped more than once
    Buffer original(7, 3, 2);
    for (int i = 0; i < added; ++i) add_numbered(original, i);
    const Matrix<float> obs = original.observations();
    const Matrix<float> act = original.actions();
    const Matrix<float> next = original.next_observations();
    const RowVector<float> rew = original.rewards();
    const RowVector<float> term = original.terminations();
    const RowVector<float> trunc = original.truncations();
    Buffer restored(7, 3, 2);
    restored.restore(obs, act, next, rew, term, trunc, original.size(), original.position());
    EXPECT_EQ(restored.size(), original.size());
    EXPECT_EQ(restored.position(), original.position());
    EXPECT_EQ(restored.observations(), original.observations());
    EXPECT_EQ(restored.truncations(), original.truncations());
    // Same future: the same additions and the same samples.
    add_numbered(original, 100);
    add_numbered(restored, 100);
    Buffer::Batch a, b;
    Rng rng_a(11), rng_b(11);
    original.sample(32, rng_a, a);
    restored.sample(32, rng_b, b);
    EXPECT_EQ(a.obs, b.obs);
    EXPECT_EQ(a.action, b.action);
    EXPECT_EQ(a.next_obs, b.next_obs);
    EXPECT_EQ(a.reward, b.reward);
    EXPECT_EQ(a.terminated, b.terminated);
    EXPECT_EQ(a.truncated, b.truncated);
  }
}

TEST(ReplayBuffer, RestoreRejectsInconsistentState) {
  Buffer source(4, 3, 2);
  for (int i = 0; i < 2; ++i) add_numbered(source, i);
  const Matrix<float> obs = source.observations();
  const Matrix<float> act = source.actions();
  const Matrix<float> next = source.next_observations();
  const RowVector<float> rew = source.rewards();
  const RowVector<float> term = source.terminations();
  const RowVector<float> trunc = source.truncations();
  Buffer target(4, 3, 2);
  add_numbered(target, 42);
  EXPECT_THROW(target.restore(obs.leftCols(3), act, next, rew, term, trunc, 2, 2),
               std::invalid_argument);
  EXPECT_THROW(target.restore(obs, act.topRows(1), next, rew, term, trunc, 2, 2),
               std::invalid_argument);
  EXPECT_THROW(target.restore(obs, act, next, rew, term, trunc, 5, 0), std::invalid_argument);
  EXPECT_THROW(target.restore(obs, act, next, rew, term, trunc, 2, 4), std::invalid_argument);
  EXPECT_THROW(target.restore(obs, act, next, rew, term, trunc, 2, 1), std::invalid_argument);
  RowVector<float> bad_flags = term;
  bad_flags[1] = 0.5f;
  EXPECT_THROW(target.restore(obs, act, next, rew, bad_flags, trunc, 2, 2), std::invalid_argument);
  Matrix<float> bad_obs = obs;
  bad_obs(1, 0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(target.restore(bad_obs, act, next, rew, term, trunc, 2, 2), std::invalid_argument);
  // Unchanged after the failures.
  EXPECT_EQ(target.size(), 1);
  EXPECT_EQ(target.observations()(0, 0), 42.0f);
  // Unused slots are not checked (a NaN beyond size is fine).
  bad_obs(1, 0) = 0.0f;
  bad_obs(0, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NO_THROW(target.restore(bad_obs, act, next, rew, term, trunc, 2, 2));
}

TEST(ReplayBuffer, UniformIndexCoversTheRange) {
  Rng rng(5);
  EXPECT_EQ(uniform_index(rng, 1), 0);
  std::vector<int> counts(3, 0);
  for (int k = 0; k < 30000; ++k) {
    const Index i = uniform_index(rng, 3);
    ASSERT_GE(i, 0);
    ASSERT_LT(i, 3);
    ++counts[static_cast<std::size_t>(i)];
  }
  for (int c : counts) EXPECT_NEAR(c, 10000, 500);  // 5.8 standard deviations
}

// Issue 23 item 9: uniform_index(rng, 0) divided by zero (the process died of SIGFPE). An empty
// or negative range is refused with std::invalid_argument, before the engine is drawn from.
TEST(ReplayBuffer, UniformIndexRefusesAnEmptyRange) {
  Rng rng(5);
  const Rng before = rng;
  for (const Index n : {Index{0}, Index{-3}}) {
    try {
      uniform_index(rng, n);
      ADD_FAILURE() << "uniform_index accepted n = " << n;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "uniform_index: the range [0, " + std::to_string(n) +
                                           ") is empty; n must be positive");
    }
  }
  EXPECT_EQ(rng, before);
}

// Issue 9: a capacity >= 2^31 ended in a bare std::bad_alloc. The limits are checked before any
// arithmetic or allocation, naming the value and the limit.
TEST(ReplayBuffer, SizesBeyondTheDocumentedLimitsAreRefusedBeforeAllocating) {
  const auto refused = [](Index capacity, Index obs_dim, Index act_dim,
                          const std::string& fragment) {
    try {
      Buffer b(capacity, obs_dim, act_dim);
      ADD_FAILURE() << "accepted capacity " << capacity << ", dims " << obs_dim << ", " << act_dim;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  refused(Index{1} << 31, 3, 1, "capacity must be in [1, 1073741824], got 2147483648");
  refused(std::numeric_limits<Index>::max(), 3, 1, "capacity must be in [1, 1073741824]");
  refused(0, 3, 1, "capacity");
  refused(10, Index{1} << 40, 1, "obs_dim and act_dim must be in [1, 16777216]");
  refused(10, 3, std::numeric_limits<Index>::max(), "obs_dim and act_dim");
  // Each factor within its limit, their product beyond the byte limit.
  refused(Buffer::kMaxCapacity, Buffer::kMaxDim, Buffer::kMaxDim, "exceeds the limit of");
  EXPECT_NO_THROW(Buffer(Buffer::kMaxDim / 8, 1, 1));
}

// Within the limits but beyond what the system provides (the observations alone are 2^47 bytes,
// more than a 47-bit address space can map): the std::bad_alloc names the bytes asked for.
TEST(ReplayBuffer, AnAllocationFailureSaysHowManyBytesWereAskedFor) {
  try {
    Buffer b(Buffer::kMaxCapacity, Index{1} << 15, 1);
    ADD_FAILURE() << "allocated 2^48 bytes";
  } catch (const std::bad_alloc& e) {
    EXPECT_NE(std::string(e.what()).find("cannot allocate 281492156579840 bytes"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace replay_buffer_test
}  // namespace simba
