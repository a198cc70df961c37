#include "kiln/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace kiln {

void parallel_copy(void* dst, const void* src, std::size_t bytes) {
  const std::size_t threads = std::max(1u, std::thread::hardware_concurrency());
  if (bytes < (std::size_t(16) << 20) || threads == 1) {
    std::memcpy(dst, src, bytes);
    return;
  }
  const std::size_t chunk = (bytes / threads + 4095) / 4096 * 4096;
  std::vector<std::thread> pool;
  for (std::size_t start = 0; start < bytes; start += chunk) {
    const std::size_t n = std::min(chunk, bytes - start);
    pool.emplace_back([=] { std::memcpy(static_cast<char*>(dst) + start, static_cast<const char*>(src) + start, n); });
  }
  for (auto& t : pool) t.join();
}

void parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t)>& body) {
  const std::size_t threads = std::max(1u, std::thread::hardware_concurrency());
  if (threads == 1 || n < 2) {
    body(0, n);
    return;
  }
  const std::size_t chunk = (n + threads - 1) / threads;
  std::vector<std::thread> pool;
  for (std::size_t start = chunk; start < n; start += chunk)
    pool.emplace_back([&, start] { body(start, std::min(n, start + chunk)); });
  body(0, std::min(n, chunk));
  for (auto& t : pool) t.join();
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
