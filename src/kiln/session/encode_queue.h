#pragma once
// Writes outputs on a thread of its own while the next task computes.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace kiln {

// At most `depth` jobs wait (each holds its result's image): push() then blocks, and says for how
// long. Depth 0 runs each job at once, on the caller's thread. After a job fails, the jobs queued
// behind it are dropped, not run: a bake ends at its first failed write, whatever the timing.
class EncodeQueue {
 public:
  explicit EncodeQueue(std::size_t depth);
  ~EncodeQueue();  // waits for the jobs; an error is then already on its way out
  EncodeQueue(const EncodeQueue&) = delete;
  EncodeQueue& operator=(const EncodeQueue&) = delete;

  // Queues `job`; returns the milliseconds it waited for room. Rethrows an earlier job's failure.
  double push(std::function<void()> job);
  // Waits until every job is done; rethrows the first that failed. Returns the milliseconds waited.
  double close();

 private:
  void loop();
  std::size_t depth_;
  std::mutex mutex_;
  std::condition_variable ready_, room_;
  std::deque<std::function<void()>> jobs_;
  bool closing_ = false;
  std::exception_ptr failure_;
  bool failed_ = false;  // a job failed: the ones queued after it are dropped
  std::thread worker_;   // last: started once the members it uses exist
};

}  // namespace kiln
