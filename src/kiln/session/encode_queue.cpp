#include "kiln/session/encode_queue.h"

#include <chrono>
#include <utility>

namespace kiln {

namespace {

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

EncodeQueue::EncodeQueue(std::size_t depth) : depth_(depth), worker_([this] { loop(); }) {}

EncodeQueue::~EncodeQueue() {
  try {
    close();
  } catch (...) {  // an error is already on its way out; the earlier writes are whole
  }
}

double EncodeQueue::push(std::function<void()> job) {
  const auto start = std::chrono::steady_clock::now();
  if (depth_ == 0) {  // no overlap: encode here and now
    job();
    return 0;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  room_.wait(lock, [&] { return jobs_.size() < depth_ || failure_; });
  if (failure_) std::rethrow_exception(std::exchange(failure_, nullptr));
  jobs_.push_back(std::move(job));
  ready_.notify_one();
  return ms_since(start);
}

double EncodeQueue::close() {
  const auto start = std::chrono::steady_clock::now();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
    ready_.notify_one();
  }
  if (worker_.joinable()) worker_.join();
  if (failure_) std::rethrow_exception(std::exchange(failure_, nullptr));
  return ms_since(start);
}

void EncodeQueue::loop() {
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      ready_.wait(lock, [&] { return !jobs_.empty() || closing_; });
      if (jobs_.empty()) return;
      if (failed_) {  // the bake stops at a failed write: what was queued after it is not written
        jobs_.clear();
        room_.notify_all();
        continue;
      }
      job = std::move(jobs_.front());
    }
    try {
      job();
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!failure_) failure_ = std::current_exception();
      failed_ = true;  // stays set when push() hands the failure on
    }
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.pop_front();  // only now: a waiting result's memory counts until it is written
    room_.notify_all();
  }
}

}  // namespace kiln
