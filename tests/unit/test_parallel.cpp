// core/parallel: every index visited once, blocks contiguous, and an exception a block throws
// carried back to the caller (it once ended the process from a worker thread).
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

#include "kiln/core/parallel.h"

namespace {

TEST(Parallel, EveryIndexOnceInContiguousBlocks) {
  std::vector<std::atomic<int>> seen(100003);
  kiln::parallel_for(seen.size(), [&](std::size_t begin, std::size_t end) {
    ASSERT_LT(begin, end);
    for (std::size_t i = begin; i < end; ++i) ++seen[i];
  });
  for (std::size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i].load(), 1) << i;
}

TEST(Parallel, AnExceptionInABlockReachesTheCaller) {
  EXPECT_THROW(kiln::parallel_for(1000,
                                  [](std::size_t begin, std::size_t end) {
                                    if (begin <= 700 && 700 < end) throw std::runtime_error("index 700");
                                  }),
               std::runtime_error);
  // The pool is whole afterwards.
  std::atomic<std::size_t> sum{0};
  kiln::parallel_for(1000, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) sum += i;
  });
  EXPECT_EQ(sum.load(), 999u * 1000u / 2);
}

TEST(Parallel, ConcurrentlyRunsEveryTaskThenThrowsTheFirstError) {
  std::atomic<int> ran{0};
  EXPECT_THROW(kiln::concurrently(20, 8,
                                  [&](std::size_t i) {
                                    ++ran;
                                    if (i % 5 == 0) throw std::runtime_error("a server's refusal");
                                  }),
               std::runtime_error);
  EXPECT_EQ(ran.load(), 20);  // the others still ran
}

TEST(Parallel, ACopyOfManyPiecesIsExact) {
  std::vector<unsigned char> src((std::size_t(37) << 20) + 123), dst(src.size());
  for (std::size_t i = 0; i < src.size(); ++i) src[i] = static_cast<unsigned char>(i * 2654435761u >> 24);
  kiln::parallel_copy(dst.data(), src.data(), src.size());
  EXPECT_EQ(dst, src);
}

}  // namespace
