#pragma once
// The one thread fan-out of the host: work split over threads, each thread's exception caught
// and the first rethrown once all have stopped, so that a failure never leaves a thread running
// or an exception unseen.
#include <cstddef>
#include <functional>

namespace tuv {

// fn(t) for t in [0, threads), each on its own thread (t = 0 on the caller's); returns when all
// have returned, then rethrows the exception of the lowest t that threw, if any.
void onThreads(size_t threads, const std::function<void(size_t thread)>& fn);

// fn(thread, task) for every task in [0, tasks), on up to `threads` threads that each take the
// next task; once a task throws, no thread starts another, and the first exception is rethrown.
void parallelFor(size_t tasks, size_t threads, const std::function<void(size_t thread, size_t task)>& fn);

}  // namespace tuv
