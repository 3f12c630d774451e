#include "host/core/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace tuv {

void onThreads(size_t threads, const std::function<void(size_t)>& fn) {
  std::vector<std::exception_ptr> failures(threads);
  auto run = [&](size_t t) {
    try {
      fn(t);
    } catch (...) {
      failures[t] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(run, t);
  if (threads > 0) run(0);
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& f : failures)
    if (f) std::rethrow_exception(f);
}

void parallelFor(size_t tasks, size_t threads, const std::function<void(size_t, size_t)>& fn) {
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  onThreads(std::min(tasks, std::max<size_t>(threads, 1)), [&](size_t t) {
    try {
      for (size_t k = next++; k < tasks && !failed; k = next++) fn(t, k);
    } catch (...) {
      failed = true;
      throw;
    }
  });
}

}  // namespace tuv
