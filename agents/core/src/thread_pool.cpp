#include "aacher/learning/thread_pool.hpp"

#include <Eigen/Core>

namespace aacher::learning {

ThreadPool::ThreadPool(unsigned threads) {
  Eigen::initParallel();  // Eigen's GEMM cache-size statics get set up before several threads use them
  for (unsigned i = 1; i < threads; ++i) workers_.emplace_back([this] { worker_loop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (auto &w : workers_) w.join();
}

void ThreadPool::work() {
  for (size_t i = next_.fetch_add(1); i < tasks_; i = next_.fetch_add(1)) call_(ctx_, i);
}

void ThreadPool::run_impl(size_t tasks, void (*call)(void *, size_t), void *ctx) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    call_ = call;
    ctx_ = ctx;
    tasks_ = tasks;
    next_.store(0);
    active_ = static_cast<unsigned>(workers_.size());
    ++generation_;
  }
  start_cv_.notify_all();
  work();
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [this] { return active_ == 0; });
}

void ThreadPool::worker_loop() {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    work();
    std::lock_guard<std::mutex> lock(mutex_);
    if (--active_ == 0) done_cv_.notify_one();
  }
}

}  // namespace aacher::learning
