// A fixed set of worker threads that run the parts of one parallel loop; the caller takes part 0.
// Work is split statically, so which thread computes what never depends on timing: results are
// bit-identical for a given thread count.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace mira::core {

class ThreadPool {
 public:
  // `threads` >= 1 in all, counting the calling thread (so threads - 1 workers are started).
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int Threads() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls part(i) for i in [0, Threads()) (part 0 on the calling thread) and waits for all.
  // The first exception thrown by a part is rethrown here.
  void Run(const std::function<void(int)>& part);
  // Calls part(i) for i in [0, parts), parts <= Threads(): on the calling thread alone when
  // parts is 1 (no hand-off), else through Run (the threads past `parts` idle).
  void RunParts(int parts, const std::function<void(int)>& part);

  // The half-open range [begin, end) of `n` items that part `i` of `parts` takes.
  static std::pair<int, int> Split(int n, int parts, int i);

  // How long a worker waits for the next job, and the caller for the workers, by polling before
  // it sleeps: a PPO update hands off three jobs per minibatch, a fraction of a millisecond
  // apart, and waking a sleeping thread costs tens of microseconds.
  static constexpr double kSpinSeconds = 100e-6;

 private:
  void Work(int index);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  const std::function<void(int)>* job_ = nullptr;  // written before generation_ moves on
  std::atomic<uint64_t> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> stop_{false};
  std::exception_ptr error_;  // under mutex_
};

}  // namespace mira::core
