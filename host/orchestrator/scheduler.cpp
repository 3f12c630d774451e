#include "host/orchestrator/scheduler.hpp"

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <unistd.h>

#include "host/core/errors.hpp"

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
  if (s.count < 1 || s.index < 0 || s.index >= s.count)
    throw UsageError("--shard " + spec + ": need 0 <= i < N");
  return s;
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

std::string formatSeconds(double s) {
  char buf[32];
  if (s < 60)
    std::snprintf(buf, sizeof buf, "%.1fs", s);
  else
    std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  return buf;
}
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
  return runSlots(frames, names, [&](size_t slot) { return factory(*devices_[slot]); }, skipped);
}

RunSummary FrameScheduler::run(const std::vector<size_t>& frames, const CpuWorkerFactory& factory, size_t skipped) {
  std::vector<std::string> names;
  for (int i = 0; i < threads_; ++i) names.push_back("cpu thread " + std::to_string(i));
  return runSlots(frames, names, [&](size_t) { return factory(); }, skipped);
}

RunSummary FrameScheduler::runSlots(const std::vector<size_t>& frames, const std::vector<std::string>& slotNames,
                                    const SlotFactory& factory, size_t skipped) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const bool live = !quiet_ && ::isatty(2);
  const TestHooks hooks;

  std::mutex mutex;
  std::condition_variable changed;
  std::deque<size_t> queue(frames.begin(), frames.end());
  size_t inFlight = 0, done = 0;
  std::exception_ptr fatal;  // bad input: stop everything
  std::string lastDeviceError;
  RunSummary summary;
  summary.skipped = skipped;
  auto lastPrint = Clock::now() - std::chrono::seconds(1);

  auto printProgress = [&](bool force) {  // caller holds the mutex
    if (!live) return;
    const auto now = Clock::now();
    if (!force && now - lastPrint < std::chrono::milliseconds(200)) return;
    lastPrint = now;
    const double elapsed = std::chrono::duration<double>(now - start).count();
    const double rate = elapsed > 0 ? done / elapsed : 0;
    const double eta = rate > 0 ? (frames.size() - done) / rate : 0;
    std::fprintf(stderr, "\r%s: %zu/%zu frames  %.2f frames/s  ETA %s   ", label_.c_str(), done, frames.size(), rate,
                 formatSeconds(eta).c_str());
    std::fflush(stderr);
  };

  auto workerLoop = [&](size_t slot) {
    const std::string& deviceName = slotNames[slot];
    std::unique_ptr<FrameWorker> worker;
    size_t mine = 0;
    auto retire = [&](const std::string& why) {  // caller holds the mutex
      summary.retired.push_back(deviceName + ": " + why);
      lastDeviceError = deviceName + ": " + why;
      if (!quiet_)
        std::fprintf(stderr, "%stuv: warning: device %s retired: %s\n", live ? "\n" : "", deviceName.c_str(),
                     why.c_str());
      changed.notify_all();
    };
    try {
      worker = factory(slot);
    } catch (const InputError&) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!fatal) fatal = std::current_exception();
      changed.notify_all();
      return;
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex);
      retire(describe(e));
      return;
    }
    for (;;) {
      size_t frame;
      {
        std::unique_lock<std::mutex> lock(mutex);
        // Wait while others still hold frames: a failing device may hand its frame back.
        changed.wait(lock, [&] { return fatal || !queue.empty() || inFlight == 0; });
        if (fatal || queue.empty()) return;
        frame = queue.front();
        queue.pop_front();
        ++inFlight;
      }
      try {
        if (static_cast<int>(slot) == hooks.failDevice && mine >= hooks.failAfter)
          throw Error("test hook TUV_TEST_FAIL_DEVICE: simulated device failure");
        if (hooks.delayMs > 0) std::this_thread::sleep_for(std::chrono::milliseconds(hooks.delayMs));
        worker->process(frame);
        std::lock_guard<std::mutex> lock(mutex);
        --inFlight;
        ++done;
        ++mine;
        ++summary.framesPerDevice[deviceName];
        printProgress(false);
        changed.notify_all();
      } catch (const InputError&) {
        std::lock_guard<std::mutex> lock(mutex);
        --inFlight;
        if (!fatal) fatal = std::current_exception();
        changed.notify_all();
        return;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex);
        --inFlight;
        queue.push_front(frame);  // another device takes it
        retire("frame " + std::to_string(frame) + ": " + describe(e));
        return;
      }
    }
  };

  std::vector<std::thread> threads;
  for (size_t i = 0; i < slotNames.size(); ++i) threads.emplace_back(workerLoop, i);
  for (auto& t : threads) t.join();

  summary.processed = done;
  summary.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (live) std::fprintf(stderr, "\n");
  if (fatal) std::rethrow_exception(fatal);
  if (!queue.empty())
    throw Error("every device failed (" + std::to_string(slotNames.size()) + " tried), " +
                std::to_string(queue.size()) + " frame(s) not done; last: " + lastDeviceError);
  if (!quiet_) {
    std::fprintf(stderr, "%s: %zu frame(s) done, %zu already there, in %s on %zu device(s)\n", label_.c_str(),
                 summary.processed, summary.skipped, formatSeconds(summary.seconds).c_str(),
                 summary.framesPerDevice.size());
  }
  return summary;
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
