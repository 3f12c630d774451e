// host/core/parallel.hpp: the one thread fan-out.
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include "host/core/parallel.hpp"

using namespace tuv;

TEST_CASE("onThreads runs each index once, waits for every thread, and rethrows the lowest index's exception") {
  std::vector<int> ran(4, 0);
  onThreads(4, [&](size_t t) { ++ran[t]; });
  CHECK(ran == std::vector<int>{1, 1, 1, 1});
  onThreads(0, [&](size_t) { FAIL("no thread expected"); });

  std::atomic<int> finished{0};
  auto failing = [&](size_t t) {
    if (t == 3) throw std::runtime_error("three");
    if (t == 1) throw std::runtime_error("one");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ++finished;
  };
  try {
    onThreads(4, failing);
    FAIL("an exception expected");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()) == "one");
  }
  CHECK(finished == 2);  // the others ran to their end before the rethrow
}

TEST_CASE("parallelFor does every task once over its threads, and starts none after one throws") {
  std::vector<std::atomic<int>> done(100);
  std::atomic<size_t> widest{0};
  parallelFor(done.size(), 3, [&](size_t thread, size_t task) {
    ++done[task];
    size_t seen = widest;
    while (thread + 1 > seen && !widest.compare_exchange_weak(seen, thread + 1)) {
    }
  });
  for (const auto& d : done) CHECK(d == 1);
  CHECK(widest <= 3);

  // One thread: tasks run in order, so the throw at task 5 is the last task that starts.
  std::vector<size_t> started;
  CHECK_THROWS_AS(parallelFor(50, 1,
                              [&](size_t, size_t task) {
                                started.push_back(task);
                                if (task == 5) throw std::runtime_error("five");
                              }),
                  std::runtime_error);
  CHECK(started == std::vector<size_t>{0, 1, 2, 3, 4, 5});
  // No thread asked for: one runs all the same.
  size_t count = 0;
  parallelFor(7, 0, [&](size_t, size_t) { ++count; });
  CHECK(count == 7);
}
