#pragma once
// Splits a sequence's frames across devices (docs/ARCHITECTURE.md, "A frame through the stages"). One worker thread
// per device, each owning what it builds on that device; workers pull frame indices from one
// shared queue, so fast and slow devices balance themselves. A frame whose device throws goes
// back to the queue for another device and that device is retired; the run fails only when no
// device is left, or at once on bad input (tuv::InputError), which no other device would
// process better.
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "host/runtime/opencl.hpp"

namespace tuv {

// --shard i/N: this process's share of the frames, for cluster array jobs. i counts from 0;
// shard i takes the i-th of N contiguous blocks.
struct Shard {
  int index = 0;
  int count = 1;
  static Shard parse(const std::string& spec);  // throws UsageError
  // A SLURM array task's shard: (SLURM_ARRAY_TASK_ID - _MIN) / _STEP of SLURM_ARRAY_TASK_COUNT;
  // none outside an array job. UsageError when the variables are inconsistent.
  static std::optional<Shard> fromSlurmArray();
  std::vector<size_t> select(size_t frames) const;
  std::string text() const { return std::to_string(index) + "/" + std::to_string(count); }
};

class FrameWorker {
 public:
  virtual ~FrameWorker() = default;
  virtual void process(size_t frame) = 0;  // writes the frame's outputs (atomically)
};
using WorkerFactory = std::function<std::unique_ptr<FrameWorker>(Device&)>;
using CpuWorkerFactory = std::function<std::unique_ptr<FrameWorker>()>;

struct RunSummary {
  size_t processed = 0;  // frames computed in this run
  size_t skipped = 0;    // frames whose outputs were already there
  double seconds = 0;
  std::map<std::string, size_t> framesPerDevice;  // "0: <device name>" -> frames
  std::vector<std::string> retired;               // "<device>: <error>"
};

// Workers that own per-device state built from the device (WarpKernels, UvOptimizer, ...) and
// process a frame with fn(state, frame).
template <class State, class Fn>
WorkerFactory workersWith(Fn fn) {
  struct Worker : FrameWorker {
    State state;
    Fn fn;
    Worker(Device& d, Fn f) : state(d), fn(std::move(f)) {}
    void process(size_t frame) override { fn(state, frame); }
  };
  return [fn](Device& d) -> std::unique_ptr<FrameWorker> { return std::make_unique<Worker>(d, fn); };
}

// CPU workers that process a frame with fn(frame).
template <class Fn>
CpuWorkerFactory cpuWorkers(Fn fn) {
  struct Worker : FrameWorker {
    Fn fn;
    explicit Worker(Fn f) : fn(std::move(f)) {}
    void process(size_t frame) override { fn(frame); }
  };
  return [fn]() -> std::unique_ptr<FrameWorker> { return std::make_unique<Worker>(fn); };
}

class FrameScheduler {
 public:
  // label names the stage in progress lines ("render"). Progress goes to stderr as a live line
  // when stderr is a terminal, as one summary line at the end otherwise; quiet prints nothing.
  FrameScheduler(std::vector<std::shared_ptr<Device>> devices, std::string label, bool quiet = false);
  // For stages that run on the CPU: `threads` worker slots instead of devices.
  FrameScheduler(int threads, std::string label, bool quiet = false);

  // Processes `frames` (indices into the sequence). `skipped` only feeds the summary.
  RunSummary run(const std::vector<size_t>& frames, const WorkerFactory& factory, size_t skipped = 0);
  RunSummary run(const std::vector<size_t>& frames, const CpuWorkerFactory& factory, size_t skipped = 0);

 private:
  std::vector<std::shared_ptr<Device>> devices_;  // empty for CPU slots
  int threads_ = 0;
  std::string label_;
  bool quiet_;
  using SlotFactory = std::function<std::unique_ptr<FrameWorker>(size_t slot)>;
  RunSummary runSlots(const std::vector<size_t>& frames, const std::vector<std::string>& slotNames,
                      const SlotFactory& factory, size_t skipped);
};

// A stage's run: `pending` frames (`skipped` already done) on the devices `deviceSpec` selects
// (see effectiveDeviceSpec), or on `threads` CPU slots; with nothing pending it only says so.
RunSummary runOnDevices(const std::string& label, const std::string& deviceSpec, bool quiet,
                        const std::vector<size_t>& pending, size_t skipped, const WorkerFactory& factory);
RunSummary runOnCpu(const std::string& label, int threads, bool quiet, const std::vector<size_t>& pending,
                    size_t skipped, const CpuWorkerFactory& factory);

}  // namespace tuv
