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
  // Tasks get global ticket numbers; job k owns tickets [begin, end). A task is claimed by a CAS that never
  // moves the ticket past the job's end, so a worker that wakes late for a finished job claims nothing.
  // The caller waits for its tasks to be done, not for every worker to check in (which, on a loaded
  // machine, could wait for a worker that is not even scheduled).
  struct Job {
    void (*call)(void *, size_t) = nullptr;
    void *ctx = nullptr;
    uint64_t begin = 0, end = 0;
  };
  void run_impl(size_t tasks, void (*call)(void *, size_t), void *ctx);
  void worker_loop();
  void work(const Job &job);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  uint64_t generation_ = 0;
  bool stop_ = false;
  Job job_;
  std::atomic<uint64_t> next_{0};  // next unclaimed ticket
  std::atomic<uint64_t> done_{0};  // tickets finished
};

}  // namespace aacher::learning

#endif
