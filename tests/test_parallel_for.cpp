// parallel_for / parallel_invoke: every item runs once, and the error a caller sees does not
// depend on the thread count or the schedule.
#include <gtest/gtest.h>

#include <algorithm>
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

TEST(ParallelForChunks, CoversTheRangeOnceWithFixedBoundaries) {
  for (int threads : {1, 2, 3, 0}) {
    const int n = 10007, size = 1000;
    std::vector<int> hits(static_cast<size_t>(n), 0);
    std::vector<std::pair<int, int>> bounds(static_cast<size_t>(chunk_count(n, size)));
    parallel_for_chunks(n, size, threads, [&](int begin, int end, int chunk) {
      bounds[static_cast<size_t>(chunk)] = {begin, end};
      for (int i = begin; i < end; ++i) ++hits[static_cast<size_t>(i)];
    });
    for (int i = 0; i < n; ++i)
      ASSERT_EQ(hits[static_cast<size_t>(i)], 1)
          << "item " << i << " with " << threads << " threads";
    ASSERT_EQ(bounds.size(), 11u) << "10007 items in chunks of 1000 make 11 chunks";
    for (size_t c = 0; c < bounds.size(); ++c) {
      EXPECT_EQ(bounds[c].first, static_cast<int>(c) * size) << "chunk " << c << " start";
      EXPECT_EQ(bounds[c].second, std::min(n, static_cast<int>(c + 1) * size))
          << "chunk " << c << " end";
    }
  }
  int calls = 0;
  parallel_for_chunks(0, 100, 2, [&](int, int, int) { ++calls; });
  EXPECT_EQ(calls, 0) << "an empty range must not call the work";
  EXPECT_EQ(chunk_count(0, 100), 0) << "no chunks for no items";
}

TEST(ParallelForChunks, RethrowsTheFirstChunksError) {
  try {
    parallel_for_chunks(100, 10, 2, [](int, int, int chunk) {
      if (chunk == 3 || chunk == 7) throw std::runtime_error("chunk " + std::to_string(chunk));
    });
    FAIL() << "the chunks' exceptions were swallowed";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "chunk 3") << "the lowest failing chunk's error must be rethrown";
  }
}
