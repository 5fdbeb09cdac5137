// parallel_for / parallel_invoke: every item runs once, and the error a caller sees does not
// depend on the thread count or the schedule.
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/parallel_for.h"

using namespace xparam;

TEST(ParallelFor, RunsEveryItemOnceOnAnyThreadCount) {
  for (int threads : {1, 2, 7}) {
    std::vector<std::atomic<int>> hits(100);
    parallel_for(100, threads, [&](int k) { ++hits[static_cast<size_t>(k)]; });
    for (int k = 0; k < 100; ++k)
      EXPECT_EQ(hits[static_cast<size_t>(k)].load(), 1)
          << "item " << k << " with " << threads << " threads";
  }
}

TEST(ParallelFor, LowestFailingItemWinsAfterAllFinished) {
  for (int threads : {1, 2, 4}) {
    std::atomic<int> ran{0};
    try {
      parallel_for(20, threads, [&](int k) {
        ++ran;
        if (k == 13 || k == 5) throw std::runtime_error("item " + std::to_string(k));
      });
      ADD_FAILURE() << "an item threw, so parallel_for must throw";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), "item 5")
          << "the lowest failing item's error, with " << threads << " threads";
    }
    EXPECT_EQ(ran.load(), 20) << "every item runs even when some throw";
  }
}

TEST(ParallelInvoke, FirstFailingTaskInListOrderWins) {
  for (int threads : {1, 2}) {
    int a = 0, b = 0;
    EXPECT_NO_THROW(parallel_invoke({[&] { a = 1; }, [&] { b = 2; }}, threads)) << "no error";
    EXPECT_EQ(a + b, 3) << "both tasks ran with " << threads << " threads";
    try {
      parallel_invoke(
          {[] { throw std::runtime_error("first"); }, [] { throw std::runtime_error("second"); }},
          threads);
      ADD_FAILURE() << "the tasks threw, so parallel_invoke must throw";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), "first") << "list order decides, " << threads << " threads";
    }
  }
}
