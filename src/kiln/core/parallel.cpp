#include "kiln/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace kiln {

void parallel_copy(void* dst, const void* src, std::size_t bytes) {
  if (bytes < (std::size_t(16) << 20) || std::thread::hardware_concurrency() < 2) {
    std::memcpy(dst, src, bytes);
    return;
  }
  constexpr std::size_t kPiece = std::size_t(4) << 20;  // pages, whole
  parallel_for((bytes + kPiece - 1) / kPiece, [&](std::size_t begin, std::size_t end) {
    const std::size_t from = begin * kPiece, to = std::min(bytes, end * kPiece);
    std::memcpy(static_cast<char*>(dst) + from, static_cast<const char*>(src) + from, to - from);
  });
}

void parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t)>& body) {
  if (n < 2) {
    body(0, n);
    return;
  }
  // TBB's pool, made once per process and shared by every loop; an exception a block throws
  // cancels the blocks not yet begun and is thrown here. The blocks' bounds vary from run to run:
  // every caller writes each index's result alone, so its results do not.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n),
                    [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
}

void concurrently(std::size_t n, std::size_t width, const std::function<void(std::size_t)>& task) {
  std::atomic<std::size_t> next{0};
  std::mutex lock;
  std::exception_ptr first;
  auto work = [&] {
    for (std::size_t i; (i = next++) < n;) try {
        task(i);
      } catch (...) {
        std::lock_guard hold(lock);
        if (!first) first = std::current_exception();
      }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < std::min(width, n); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (first) std::rethrow_exception(first);
}

}  // namespace kiln
