#include "host/orchestrator/scheduler.hpp"

#include <unistd.h>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"

namespace tuv {

Shard Shard::parse(const std::string& spec) {
  Shard s;
  const size_t slash = spec.find('/');
  try {
    size_t a = 0, b = 0;
    if (slash == std::string::npos) throw std::invalid_argument("");
    s.index = std::stoi(spec.substr(0, slash), &a);
    s.count = std::stoi(spec.substr(slash + 1), &b);
    if (a != slash || b != spec.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw UsageError("--shard must be i/N (e.g. 0/4), not '" + spec + "'");
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count) throw UsageError("--shard " + spec + ": need 0 <= i < N");
  return s;
}

std::optional<Shard> Shard::fromSlurmArray() {
  auto number = [](const char* name, long fallback) {
    const char* v = std::getenv(name);
    if (!v || !*v) return fallback;
    char* end = nullptr;
    const long n = std::strtol(v, &end, 10);
    if (*end != '\0') throw UsageError(std::string(name) + "=" + v + " is not a number");
    return n;
  };
  const long id = number("SLURM_ARRAY_TASK_ID", -1), count = number("SLURM_ARRAY_TASK_COUNT", -1);
  if (id < 0 || count < 0) return std::nullopt;
  const long min = number("SLURM_ARRAY_TASK_MIN", 0), step = number("SLURM_ARRAY_TASK_STEP", 1);
  const long index = step > 0 ? (id - min) / step : -1;
  if (count < 1 || index < 0 || index >= count || (id - min) % step != 0)
    throw UsageError("SLURM_ARRAY_TASK_ID " + std::to_string(id) + " is not one of " + std::to_string(count) +
                     " array tasks from " + std::to_string(min) + " by " + std::to_string(step) + ": give --shard");
  return Shard{static_cast<int>(index), static_cast<int>(count)};
}

std::vector<size_t> Shard::select(size_t frames) const {
  std::vector<size_t> out;
  const size_t begin = frames * index / count, end = frames * (index + 1) / count;
  for (size_t i = begin; i < end; ++i) out.push_back(i);
  return out;
}

namespace {
// Test hooks. TUV_TEST_FAIL_DEVICE="k:n" makes the k-th selected device throw on its (n+1)-th
// frame, as a failing GPU would; TUV_TEST_FRAME_DELAY_MS slows every frame down, so that a
// test can kill a run half-way.
struct TestHooks {
  int failDevice = -1;
  size_t failAfter = 0;
  int delayMs = 0;
  TestHooks() {
    if (const char* s = std::getenv("TUV_TEST_FAIL_DEVICE"); s && *s) {
      if (std::sscanf(s, "%d:%zu", &failDevice, &failAfter) != 2) failDevice = -1;
    }
    if (const char* s = std::getenv("TUV_TEST_FRAME_DELAY_MS"); s && *s) delayMs = std::atoi(s);
  }
};

using SlotFactoryFn = std::function<std::unique_ptr<FrameWorker>(size_t slot)>;

// One run over the slots: a worker thread per slot pulls frames from one shared queue. A frame
// whose slot throws goes back to the queue and the slot retires; bad input stops every slot.
class SlotRun {
 public:
  SlotRun(const std::string& label, bool quiet, const std::vector<size_t>& frames,
          const std::vector<std::string>& slotNames, const SlotFactoryFn& factory)
      : label_(label),
        quiet_(quiet),
        live_(!quiet && ::isatty(2)),
        total_(frames.size()),
        slotNames_(slotNames),
        factory_(factory),
        queue_(frames.begin(), frames.end()) {}

  RunSummary run(size_t skipped) {
    summary_.skipped = skipped;
    std::vector<std::thread> threads;
    for (size_t i = 0; i < slotNames_.size(); ++i) threads.emplace_back(&SlotRun::work, this, i);
    for (auto& t : threads) t.join();
    summary_.processed = done_;
    summary_.seconds = secondsSince(start_);
    if (live_) std::fprintf(stderr, "\n");
    if (fatal_) std::rethrow_exception(fatal_);
    if (!queue_.empty())
      throw Error("every device failed (" + std::to_string(slotNames_.size()) + " tried), " +
                  std::to_string(queue_.size()) + " frame(s) not done; last: " + lastDeviceError_);
    if (!quiet_) {
      std::fprintf(stderr, "%s: %zu frame(s) done, %zu already there, in %s on %zu device(s)\n", label_.c_str(),
                   summary_.processed, summary_.skipped, formatDuration(summary_.seconds).c_str(),
                   summary_.framesPerDevice.size());
    }
    return summary_;
  }

 private:
  // A worker thread: its slot's worker, then frames until none is left (or the run stops).
  void work(size_t slot) {
    const std::string& deviceName = slotNames_[slot];
    std::unique_ptr<FrameWorker> worker;
    try {
      worker = factory_(slot);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopsTheRun(e))
        stopAll();
      else
        retire(deviceName, describe(e));
      return;
    }
    size_t frame = 0;
    for (size_t mine = 0; take(frame); ++mine) {
      try {
        if (static_cast<int>(slot) == hooks_.failDevice && mine >= hooks_.failAfter)
          throw Error("test hook TUV_TEST_FAIL_DEVICE: simulated device failure");
        if (hooks_.delayMs > 0) std::this_thread::sleep_for(std::chrono::milliseconds(hooks_.delayMs));
        worker->process(frame);
        std::lock_guard<std::mutex> lock(mutex_);
        --inFlight_;
        ++done_;
        ++summary_.framesPerDevice[deviceName];
        printProgress();
        changed_.notify_all();
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex_);
        --inFlight_;
        if (stopsTheRun(e)) {
          stopAll();
          return;
        }
        queue_.push_front(frame);  // another device takes it
        retire(deviceName, "frame " + std::to_string(frame) + ": " + describe(e));
        return;
      }
    }
  }

  // The next frame to process; false when the run is over for this slot.
  bool take(size_t& frame) {
    std::unique_lock<std::mutex> lock(mutex_);
    // Wait while others still hold frames: a failing device may hand its frame back.
    changed_.wait(lock, [&] { return fatal_ || !queue_.empty() || inFlight_ == 0; });
    if (fatal_ || queue_.empty()) return false;
    frame = queue_.front();
    queue_.pop_front();
    ++inFlight_;
    return true;
  }

  // Bad input or a bad flag fails the same way on every device: it ends the run with its own
  // message, where a device's failure hands the frame to another device.
  static bool stopsTheRun(const std::exception& e) {
    return dynamic_cast<const InputError*>(&e) || dynamic_cast<const UsageError*>(&e);
  }

  // Called in a catch block, holding the mutex: the exception being handled ends the run.
  void stopAll() {
    if (!fatal_) fatal_ = std::current_exception();
    changed_.notify_all();
  }

  void retire(const std::string& deviceName, const std::string& why) {  // caller holds the mutex
    summary_.retired.push_back(deviceName + ": " + why);
    lastDeviceError_ = deviceName + ": " + why;
    if (!quiet_)
      std::fprintf(stderr, "%stuv: warning: device %s retired: %s\n", live_ ? "\n" : "", deviceName.c_str(),
                   why.c_str());
    changed_.notify_all();
  }

  void printProgress() {  // caller holds the mutex
    if (!live_) return;
    const auto now = Clock::now();
    if (now - lastPrint_ < std::chrono::milliseconds(200)) return;
    lastPrint_ = now;
    const double elapsed = secondsSince(start_);
    const double rate = elapsed > 0 ? done_ / elapsed : 0;
    const double eta = rate > 0 ? (total_ - done_) / rate : 0;
    std::fprintf(stderr, "\r%s: %zu/%zu frames  %.2f frames/s  ETA %s   ", label_.c_str(), done_, total_, rate,
                 formatDuration(eta).c_str());
    std::fflush(stderr);
  }

  const std::string& label_;
  const bool quiet_, live_;
  const size_t total_;
  const std::vector<std::string>& slotNames_;
  const SlotFactoryFn& factory_;
  const TestHooks hooks_;
  const Clock::time_point start_ = Clock::now();

  std::mutex mutex_;  // guards everything below
  std::condition_variable changed_;
  std::deque<size_t> queue_;
  size_t inFlight_ = 0, done_ = 0;
  std::exception_ptr fatal_;  // bad input: stop everything
  std::string lastDeviceError_;
  RunSummary summary_;
  Clock::time_point lastPrint_ = Clock::now() - std::chrono::seconds(1);
};
}  // namespace

FrameScheduler::FrameScheduler(std::vector<std::shared_ptr<Device>> devices, std::string label, bool quiet)
    : devices_(std::move(devices)), label_(std::move(label)), quiet_(quiet) {
  if (devices_.empty()) throw Error("no device to run on");
}

FrameScheduler::FrameScheduler(int threads, std::string label, bool quiet)
    : threads_(std::max(threads, 1)), label_(std::move(label)), quiet_(quiet) {}

RunSummary FrameScheduler::run(const std::vector<size_t>& frames, const WorkerFactory& factory, size_t skipped) {
  if (devices_.empty()) throw Error("this scheduler has CPU slots, not devices");
  std::vector<std::string> names;
  for (const auto& d : devices_) names.push_back(std::to_string(d->info().index) + ": " + d->info().name);
  return runSlots(
      frames, names, [&](size_t slot) { return factory(*devices_[slot]); }, skipped);
}

RunSummary FrameScheduler::run(const std::vector<size_t>& frames, const CpuWorkerFactory& factory, size_t skipped) {
  std::vector<std::string> names;
  for (int i = 0; i < threads_; ++i) names.push_back("cpu thread " + std::to_string(i));
  return runSlots(
      frames, names, [&](size_t) { return factory(); }, skipped);
}

RunSummary FrameScheduler::runSlots(const std::vector<size_t>& frames, const std::vector<std::string>& slotNames,
                                    const SlotFactory& factory, size_t skipped) {
  return SlotRun(label_, quiet_, frames, slotNames, factory).run(skipped);
}

namespace {
bool nothingPending(const std::string& label, bool quiet, const std::vector<size_t>& pending, size_t skipped,
                    RunSummary& summary) {
  if (!pending.empty()) return false;
  if (!quiet) std::fprintf(stderr, "%s: nothing to do, all %zu output(s) already there\n", label.c_str(), skipped);
  summary.skipped = skipped;
  return true;
}
}  // namespace

RunSummary runOnDevices(const std::string& label, const std::string& deviceSpec, bool quiet,
                        const std::vector<size_t>& pending, size_t skipped, const WorkerFactory& factory) {
  RunSummary summary;
  if (nothingPending(label, quiet, pending, skipped, summary)) return summary;
  FrameScheduler scheduler(openDevices(effectiveDeviceSpec(deviceSpec)), label, quiet);
  return scheduler.run(pending, factory, skipped);
}

RunSummary runOnCpu(const std::string& label, int threads, bool quiet, const std::vector<size_t>& pending,
                    size_t skipped, const CpuWorkerFactory& factory) {
  RunSummary summary;
  if (nothingPending(label, quiet, pending, skipped, summary)) return summary;
  FrameScheduler scheduler(threads, label, quiet);
  return scheduler.run(pending, factory, skipped);
}

}  // namespace tuv
