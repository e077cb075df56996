// A step of a DMC environment allocates nothing: counted at the C allocator, which Eigen, MuJoCo
// (posix_memalign) and operator new all reach. This file replaces malloc and its relatives for the
// whole dmc_tests program, forwarding to glibc's own; the counter only counts while armed. Under
// AddressSanitizer, which owns the allocator, the replacement is left out and the test skipped.
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cstddef>

#include "simba/dmc/registry.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SIMBA_DMC_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SIMBA_DMC_COUNT_MALLOC 0
#endif
#endif
#if !defined(SIMBA_DMC_COUNT_MALLOC) && defined(__GLIBC__)
#define SIMBA_DMC_COUNT_MALLOC 1
#endif
#ifndef SIMBA_DMC_COUNT_MALLOC
#define SIMBA_DMC_COUNT_MALLOC 0
#endif

namespace simba_dmc_test {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
inline void count() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
}
}  // namespace simba_dmc_test

#if SIMBA_DMC_COUNT_MALLOC
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t n) {
  simba_dmc_test::count();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  simba_dmc_test::count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  simba_dmc_test::count();
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  simba_dmc_test::count();
  return __libc_memalign(alignment, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  simba_dmc_test::count();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  simba_dmc_test::count();
  void* p = __libc_memalign(alignment, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}
#endif

namespace {

using namespace simba;

// Steps `env` through whole episodes with both forms of step and counts the allocations of the
// steps alone (resets, which may allocate nothing either but are not per-step, are outside).
template <typename Env>
long allocations_per_episode_steps() {
  Env env;
  Rng rng(1);
  Eigen::VectorXd observation(env.observation_dim()), action(env.action_dim());
  env.reset(rng, observation);
  long counted = 0;
  for (int t = 0; t < env.max_episode_steps(); ++t) {
    for (Index i = 0; i < action.size(); ++i) action[i] = uniform(rng, -1.0, 1.0);
    simba_dmc_test::allocations = 0;
    simba_dmc_test::counting = true;
    const envs::StepResult r = t % 2 == 0 ? env.step(action, observation) : env.step(action);
    simba_dmc_test::counting = false;
    counted += simba_dmc_test::allocations;
    if (r.truncated) break;
  }
  return counted;
}

TEST(DmcAllocation, AStepAllocatesNothing) {
  if (!SIMBA_DMC_COUNT_MALLOC) GTEST_SKIP() << "the allocator belongs to the sanitizer";
  // The counter works: a vector's storage is counted.
  simba_dmc_test::allocations = 0;
  simba_dmc_test::counting = true;
  {
    Eigen::VectorXd v(1000);
    v.setZero();
  }
  simba_dmc_test::counting = false;
  ASSERT_GE(simba_dmc_test::allocations.load(), 1);

  EXPECT_EQ(allocations_per_episode_steps<dmc::CartpoleSwingup>(), 0);
  EXPECT_EQ(allocations_per_episode_steps<dmc::PendulumSwingup>(), 0);
  EXPECT_EQ(allocations_per_episode_steps<dmc::CheetahRun>(), 0);
  EXPECT_EQ(allocations_per_episode_steps<dmc::WalkerWalk>(), 0);
  EXPECT_EQ(allocations_per_episode_steps<dmc::ReacherHard>(), 0);
  EXPECT_EQ(allocations_per_episode_steps<dmc::HopperHop>(), 0);
  EXPECT_EQ(allocations_per_episode_steps<dmc::FingerSpin>(), 0);
}

}  // namespace
