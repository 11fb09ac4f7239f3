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

void ThreadPool::work(const Job &job) {
  for (;;) {
    uint64_t t = next_.load();
    do {
      if (t >= job.end) return;
    } while (!next_.compare_exchange_weak(t, t + 1));
    job.call(job.ctx, size_t(t - job.begin));
    if (done_.fetch_add(1) + 1 == job.end) {
      std::lock_guard<std::mutex> lock(mutex_);
      done_cv_.notify_all();
    }
  }
}

void ThreadPool::run_impl(size_t tasks, void (*call)(void *, size_t), void *ctx) {
  Job job;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job.call = call;
    job.ctx = ctx;
    job.begin = next_.load();  // == done_: the previous job is complete
    job.end = job.begin + tasks;
    job_ = job;
    ++generation_;
  }
  start_cv_.notify_all();
  work(job);
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [&] { return done_.load() >= job.end; });
}

void ThreadPool::worker_loop() {
  uint64_t seen = 0;
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      job = job_;
    }
    work(job);
  }
}

}  // namespace aacher::learning
