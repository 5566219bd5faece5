#include "mira/core/thread_pool.h"

#include <chrono>

#include "mira/core/check.h"

namespace mira::core {

namespace {

// Polls `ready` for up to ThreadPool::kSpinSeconds; true once it holds.
template <class Ready>
bool SpinUntil(const Ready& ready) {
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(ThreadPool::kSpinSeconds);
  while (true) {
    for (int i = 0; i < 64; ++i) {
      if (ready()) return true;
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    }
    if (std::chrono::steady_clock::now() >= until) return ready();
  }
}

}  // namespace

ThreadPool::ThreadPool(int threads) {
  MIRA_CHECK(threads >= 1, "a pool needs at least the calling thread");
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i] { Work(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_.notify_all();
  for (auto& w : workers_) w.join();
}

void ThreadPool::RunParts(int parts, const std::function<void(int)>& part) {
  MIRA_CHECK(parts >= 1 && parts <= Threads(), "parts must be between 1 and the thread count");
  if (parts == 1) {
    part(0);
    return;
  }
  Run([&](int p) {
    if (p < parts) part(p);
  });
}

std::pair<int, int> ThreadPool::Split(int n, int parts, int i) {
  const int base = n / parts;
  const int extra = n % parts;
  const int begin = i * base + std::min(i, extra);
  return {begin, begin + base + (i < extra ? 1 : 0)};
}

void ThreadPool::Work(int index) {
  uint64_t seen = 0;
  while (true) {
    const auto posted = [&] { return stop_.load() || generation_.load() != seen; };
    if (!SpinUntil(posted)) {
      std::unique_lock<std::mutex> lock(mutex_);
      start_.wait(lock, posted);
    }
    if (stop_) return;
    seen = generation_.load();
    const std::function<void(int)>* job = job_;
    std::exception_ptr error;
    try {
      (*job)(index);
    } catch (...) {
      error = std::current_exception();
    }
    if (error) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = error;
    }
    if (pending_.fetch_sub(1) == 1) {
      // Under the mutex, so that a caller between its check and its wait cannot miss it.
      std::lock_guard<std::mutex> lock(mutex_);
      done_.notify_one();
    }
  }
}

void ThreadPool::Run(const std::function<void(int)>& part) {
  if (workers_.empty()) {
    part(0);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = &part;
    error_ = nullptr;
    pending_ = static_cast<int>(workers_.size());
    ++generation_;
  }
  start_.notify_all();
  std::exception_ptr error;
  try {
    part(0);
  } catch (...) {
    error = std::current_exception();
  }
  const auto finished = [&] { return pending_.load() == 0; };
  if (!SpinUntil(finished)) {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, finished);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  job_ = nullptr;
  if (!error) error = error_;
  if (error) std::rethrow_exception(error);
}

}  // namespace mira::core
