// for_column_blocks (core/parallel.hpp) and the layers' passes that use it: the same bits at one
// thread and at two.
#include "simba/core/parallel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <utility>
#include <vector>

#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/layers/residual_block.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/value_head.hpp"

namespace simba {
namespace parallel_test {
namespace {

// Restores Eigen's thread count when a test ends.
class ThreadCount {
 public:
  ThreadCount() : saved_(Eigen::nbThreads()) {}
  ~ThreadCount() { Eigen::setNbThreads(saved_); }
  ThreadCount(const ThreadCount&) = delete;
  ThreadCount& operator=(const ThreadCount&) = delete;

 private:
  int saved_;
};

bool built_with_openmp() {
#ifdef _OPENMP
  return true;
#else
  return false;
#endif
}

std::vector<std::pair<Index, Index>> blocks_of(Index cols, Index rows) {
  std::vector<std::pair<Index, Index>> blocks;
  // The blocks may run on several threads: one push_back at a time.
  for_column_blocks(cols, rows, [&](Index begin, Index count) {
#ifdef _OPENMP
#pragma omp critical(simba_parallel_test)
#endif
    blocks.emplace_back(begin, count);
  });
  std::sort(blocks.begin(), blocks.end());
  return blocks;
}

// The blocks, sorted by begin, tile [0, cols) with no gap, overlap or empty block.
void expect_partition(const std::vector<std::pair<Index, Index>>& blocks, Index cols) {
  Index next = 0;
  for (const auto& [begin, count] : blocks) {
    EXPECT_EQ(begin, next);
    EXPECT_GT(count, 0);
    next = begin + count;
  }
  EXPECT_EQ(next, cols);
}

TEST(ForColumnBlocks, SerialAtOneThread) {
  ThreadCount restore;
  Eigen::setNbThreads(1);
  EXPECT_EQ(column_block_count(256, 512), 1);
  const auto blocks = blocks_of(256, 512);
  ASSERT_EQ(blocks.size(), 1u);
  EXPECT_EQ(blocks[0], std::make_pair(Index(0), Index(256)));
}

TEST(ForColumnBlocks, SerialBelowTheThreshold) {
  ThreadCount restore;
  Eigen::setNbThreads(2);
  // 127 x 256 = 32512 < 32768 elements: one call.
  EXPECT_EQ(column_block_count(256, 127), 1);
  const auto blocks = blocks_of(256, 127);
  ASSERT_EQ(blocks.size(), 1u);
  EXPECT_EQ(blocks[0], std::make_pair(Index(0), Index(256)));
  // An empty pass still makes its one call.
  const auto empty = blocks_of(0, 512);
  ASSERT_EQ(empty.size(), 1u);
  EXPECT_EQ(empty[0], std::make_pair(Index(0), Index(0)));
}

TEST(ForColumnBlocks, BlocksCoverEveryColumnOnce) {
  if (!built_with_openmp()) GTEST_SKIP() << "built without OpenMP: every pass is serial";
  ThreadCount restore;
  for (const int threads : {2, 3, 4}) {
    Eigen::setNbThreads(threads);
    for (const Index cols : {2, 3, 7, 256, 257}) {
      const Index rows = kMinParallelElements;  // every shape above the threshold
      const int expected = static_cast<int>(std::min<Index>(threads, cols));
      EXPECT_EQ(column_block_count(cols, rows), expected) << threads << " threads, " << cols;
      const auto blocks = blocks_of(cols, rows);
      EXPECT_EQ(static_cast<int>(blocks.size()), expected) << threads << " threads, " << cols;
      expect_partition(blocks, cols);
      // Block b of t is [cols * b / t, cols * (b + 1) / t).
      for (int b = 0; b < static_cast<int>(blocks.size()); ++b)
        EXPECT_EQ(blocks[b].first, cols * b / expected);
    }
  }
  // One column cannot be split.
  Eigen::setNbThreads(2);
  EXPECT_EQ(column_block_count(1, 2 * kMinParallelElements), 1);
}

TEST(ForColumnBlocks, SerialInsideAParallelRegion) {
  if (!built_with_openmp()) GTEST_SKIP() << "built without OpenMP: every pass is serial";
  ThreadCount restore;
  Eigen::setNbThreads(2);
  int inside[2] = {-1, -1};  // the block count each thread of the team sees (-1: did not run)
#ifdef _OPENMP
#pragma omp parallel num_threads(2)
  inside[omp_get_thread_num()] = column_block_count(256, 512);
#endif
  EXPECT_EQ(inside[0], 1);
  EXPECT_TRUE(inside[1] == -1 || inside[1] == 1) << inside[1];
}

// What one forward+backward of a layer or network produces.
struct Pass {
  Eigen::MatrixXf output, input_grad;
  Eigen::VectorXf param_grads;
};

template <class Net>
Pass run(Net& net, ParameterStore<float>& store, const Eigen::MatrixXf& x,
         const Eigen::MatrixXf& dy, int threads) {
  Eigen::setNbThreads(threads);
  store.grads().setZero();
  Pass p;
  p.output = net.forward(x);
  p.input_grad = net.backward(dy);
  p.param_grads = store.grads();
  return p;
}

Eigen::MatrixXf normal(Index rows, Index cols, Rng& rng) {
  Eigen::MatrixXf m(rows, cols);
  fill_standard_normal(m, rng);
  return m;
}

// Runs one forward+backward at 1 thread and then at 2 on the same parameters and data, and expects
// exactly the same outputs, input gradients and parameter gradients.
template <class Net>
void expect_same_bits(Net& net, ParameterStore<float>& store, Index in, Index out, Index batch,
                      Index split_rows = 0) {
  if (!built_with_openmp()) GTEST_SKIP() << "built without OpenMP: every pass is serial";
  ThreadCount restore;
  Rng rng(7);
  net.reset_parameters(rng);
  store.values() += 0.1f * normal(store.size(), 1, rng);  // non-trivial biases and LN affine maps
  const Eigen::MatrixXf x = normal(in, batch, rng);
  const Eigen::MatrixXf dy = normal(out, batch, rng);
  const Pass one = run(net, store, x, dy, 1);
  const Pass two = run(net, store, x, dy, 2);
  EXPECT_TRUE(one.output == two.output);
  EXPECT_TRUE(one.input_grad == two.input_grad);
  EXPECT_TRUE(one.param_grads == two.param_grads);
  // The two-thread run did split (a pass of split_rows rows; by default the larger end's).
  EXPECT_EQ(column_block_count(batch, split_rows > 0 ? split_rows : std::max(in, out)), 2);
}

// Shapes: Eigen's own GEMM does not give the same bits at one thread and at two (seen on 512-wide
// products: it splits each product between its threads), so the layers with products are tested at
// shapes whose products Eigen keeps on one thread (fewer than 2 x 50000 multiply-adds, Eigen's
// Parallelizer.h) while their elementwise passes have at least kMinParallelElements elements and
// are split: a narrow layer on a wide batch. ReLU and LayerNorm have no product: the critic's
// shapes.

TEST(ParallelLayers, ReLUSameBitsAtTwoThreads) {
  ParameterStore<float> store;
  ReLU<float> relu(store, "relu", 512);
  store.allocate();
  expect_same_bits(relu, store, 512, 512, 256);
}

TEST(ParallelLayers, LayerNormSameBitsAtTwoThreads) {
  ParameterStore<float> store;
  LayerNorm<float> ln(store, "ln", 512);
  store.allocate();
  expect_same_bits(ln, store, 512, 512, 256);
}

TEST(ParallelLayers, LinearSameBitsAtTwoThreads) {
  {
    // The bias add split: output 256 x 256, products of 65536 multiply-adds.
    ParameterStore<float> store;
    Linear<float> linear(store, "fc", 1, 256);
    store.allocate();
    expect_same_bits(linear, store, 1, 256, 256);
  }
  {
    // The input copy split: input 256 x 256.
    ParameterStore<float> store;
    Linear<float> linear(store, "fc", 256, 1);
    store.allocate();
    expect_same_bits(linear, store, 256, 1, 256);
  }
}

TEST(ParallelLayers, ResidualBlockSameBitsAtTwoThreads) {
  // dim 2, expansion 1, batch 20000: passes of 40000 elements, products of 80000 multiply-adds.
  ParameterStore<float> store;
  ResidualBlock<float> block(store, "block", 2, 1);
  store.allocate();
  expect_same_bits(block, store, 2, 2, 20000, 2);
}

// The benchmark's critic (benchmarks/bench_networks.cpp: SimbaEncoder with 2 blocks and a value
// head) at width 2 and expansion 1 on a batch of 20000, for the reason above.
struct Critic {
  explicit Critic(ParameterStore<float>& store)
      : encoder(store, "enc", 3, 2, 2, SimbaEncoderOptions{1}), head(store, "head", 2) {}
  void reset_parameters(Rng& rng) {
    encoder.reset_parameters(rng);
    head.reset_parameters(rng);
  }
  const Matrix<float>& forward(const Eigen::MatrixXf& x) {
    return head.forward(encoder.forward(x));
  }
  const Matrix<float>& backward(const Eigen::MatrixXf& dq) {
    return encoder.backward(head.backward(dq));
  }
  SimbaEncoder<float> encoder;
  ValueHead<float> head;
};

TEST(ParallelLayers, CriticSameBitsAtTwoThreads) {
  ParameterStore<float> store;
  Critic critic(store);
  store.allocate();
  expect_same_bits(critic, store, 3, 1, 20000, 2);
}

}  // namespace
}  // namespace parallel_test
}  // namespace simba
