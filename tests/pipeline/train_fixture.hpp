#pragma once
// What the `tuv train` and `tuv infer` tests share: a small finished run and a tiny training.
#include <algorithm>
#include <string>

#include <catch2/catch.hpp>

#include "host/core/files.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

// A finished 6-frame synthetic run of 96 x 96 frames (made once per test process, in a folder
// of the test's own: ctest runs the tests in parallel).
inline fs::path smallRun() {
  static const fs::path run = [] {
    const std::string test = Catch::getResultCapture().getCurrentTestName();
    const fs::path dir = freshDir("train_run_" + std::to_string(fnv1a64(test) % 100000)) / "run";
    const CommandResult r =
        runTuv("run --synth --synth-frames 6 --set synth.width=96 --set synth.height=96 --set tile=32 --out " +
               dir.string() + " --until relocate 2>&1");
    REQUIRE(r.exitCode == 0);
    return dir;
  }();
  return run;
}

// A tiny network and schedule: 4 + 2 + 3 steps, a checkpoint every 2.
inline std::string tinyFlags() {
  return " --channels 8 --blocks 1 --kernel 3 --d-channels 8 --d-blocks 2 --triplets 2 --crop 16 --phase1 4"
         " --phase2 2 --phase3 3 --rate 1e-3 --phase3-rate 1e-4 --image-gradient-floor 0.01 --log-every 1"
         " --checkpoint-every 2 --sample-every 3";
}
inline bool oneLine(const CommandResult& r) { return std::count(r.output.begin(), r.output.end(), '\n') == 1; }
inline std::string trainArgs(const fs::path& model) {
  return "train --run " + smallRun().string() + " --out " + model.string() + tinyFlags();
}

// The small run's six frames of P^g in folders `a` and `b`: the same bytes, each named.
inline void checkSameFrames(const fs::path& a, const fs::path& b) {
  for (int i = 0; i < 6; ++i) {
    const std::string name = "frame" + std::to_string(i) + ".npy";
    INFO(name);
    CHECK(readFile(a / name) == readFile(b / name));
  }
}

}  // namespace tuv::test
