#pragma once
// A reader/writer lock that prefers writers: once a writer waits, new readers wait behind it, so
// the mapping thread is never starved by a stream of localize threads. Usable with
// std::shared_lock and std::unique_lock.

#include <condition_variable>
#include <mutex>

namespace tsdslam::server {

class WriterPreferringSharedMutex {
 public:
  void lock_shared() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return !writer_ && waiting_writers_ == 0; });
    ++readers_;
  }
  void unlock_shared() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--readers_ == 0) cv_.notify_all();
  }
  void lock() {
    std::unique_lock<std::mutex> lock(mutex_);
    ++waiting_writers_;
    cv_.wait(lock, [this] { return !writer_ && readers_ == 0; });
    --waiting_writers_;
    writer_ = true;
  }
  void unlock() {
    std::lock_guard<std::mutex> lock(mutex_);
    writer_ = false;
    cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  int readers_ = 0;
  int waiting_writers_ = 0;
  bool writer_ = false;
};

}  // namespace tsdslam::server
