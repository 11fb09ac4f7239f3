// A small persistent thread pool. run(n, f) calls f(i) once for every i < n, spread over the workers and the
// calling thread, and returns when all are done. Tasks must be independent (each writes its own output), so
// the results do not depend on which thread ran which task.
#ifndef AACHER_LEARNING_THREAD_POOL_HPP
#define AACHER_LEARNING_THREAD_POOL_HPP

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <type_traits>
#include <thread>
#include <vector>

namespace aacher::learning {

class ThreadPool {
 public:
  // `threads` counts the calling thread: 1 means no worker threads at all.
  explicit ThreadPool(unsigned threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool &) = delete;
  ThreadPool &operator=(const ThreadPool &) = delete;

  unsigned size() const { return static_cast<unsigned>(workers_.size()) + 1; }

  template <class F>
  void run(size_t tasks, F &&f) {
    if (workers_.empty() || tasks <= 1) {
      for (size_t i = 0; i < tasks; ++i) f(i);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    run_impl(tasks, [](void *ctx, size_t i) { (*static_cast<Fn *>(ctx))(i); }, const_cast<void *>(static_cast<const void *>(&f)));
  }

 private:
  void run_impl(size_t tasks, void (*call)(void *, size_t), void *ctx);
  void worker_loop();
  void work();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  uint64_t generation_ = 0;
  unsigned active_ = 0;
  bool stop_ = false;
  void (*call_)(void *, size_t) = nullptr;
  void *ctx_ = nullptr;
  size_t tasks_ = 0;
  std::atomic<size_t> next_{0};
};

}  // namespace aacher::learning

#endif
