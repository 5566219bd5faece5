#include "mira/core/thread_pool.h"

#include <atomic>
#include <catch2/catch.hpp>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

using mira::core::ThreadPool;

TEST_CASE("a thread pool runs every part once per job on its own thread", "[core][threads]") {
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    REQUIRE(pool.Threads() == threads);
    // Many jobs in a row, back to back (the workers still polling) and after a pause (asleep).
    std::vector<std::atomic<int>> calls(static_cast<size_t>(threads));
    for (int job = 0; job < 2000; ++job) {
      std::vector<std::thread::id> ids(static_cast<size_t>(threads));
      pool.Run([&](int p) {
        ids[static_cast<size_t>(p)] = std::this_thread::get_id();
        calls[static_cast<size_t>(p)].fetch_add(1);
      });
      CHECK(std::set<std::thread::id>(ids.begin(), ids.end()).size() ==
            static_cast<size_t>(threads));
      CHECK(ids[0] == std::this_thread::get_id());  // part 0 is the caller's
      if (job % 500 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    for (const auto& c : calls) CHECK(c.load() == 2000);
  }
}

TEST_CASE("a thread pool waits for every part and rethrows the first error", "[core][threads]") {
  ThreadPool pool(2);
  std::atomic<int> finished{0};
  pool.Run([&](int p) {
    if (p == 1) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    finished.fetch_add(1);
  });
  CHECK(finished.load() == 2);  // Run returned only after the slow worker's part
  CHECK_THROWS_WITH(pool.Run([](int p) {
    if (p == 1) throw std::runtime_error("worker failed");
  }),
                    "worker failed");
  CHECK_THROWS_WITH(pool.Run([](int p) {
    if (p == 0) throw std::runtime_error("caller failed");
  }),
                    "caller failed");
  // The pool still works after errors.
  std::atomic<int> after{0};
  pool.Run([&](int) { after.fetch_add(1); });
  CHECK(after.load() == 2);
}

TEST_CASE("RunParts runs each of its parts once and one part on the calling thread alone",
          "[core][threads]") {
  ThreadPool pool(3);
  for (int parts : {1, 2, 3}) {
    std::vector<std::atomic<int>> calls(3);
    std::vector<std::thread::id> ids(3);
    pool.RunParts(parts, [&](int p) {
      calls[static_cast<size_t>(p)].fetch_add(1);
      ids[static_cast<size_t>(p)] = std::this_thread::get_id();
    });
    for (int p = 0; p < 3; ++p) CHECK(calls[static_cast<size_t>(p)].load() == (p < parts ? 1 : 0));
    CHECK(ids[0] == std::this_thread::get_id());
  }
  CHECK_THROWS(pool.RunParts(0, [](int) {}));
  CHECK_THROWS(pool.RunParts(4, [](int) {}));
}

TEST_CASE("ThreadPool::Split covers the range in order with parts differing by at most one",
          "[core][threads]") {
  for (int n : {0, 1, 7, 64, 65}) {
    for (int parts : {1, 2, 3, 8}) {
      int next = 0;
      for (int i = 0; i < parts; ++i) {
        const auto [lo, hi] = ThreadPool::Split(n, parts, i);
        CHECK(lo == next);
        CHECK(hi - lo >= n / parts);
        CHECK(hi - lo <= n / parts + 1);
        next = hi;
      }
      CHECK(next == n);
    }
  }
}
