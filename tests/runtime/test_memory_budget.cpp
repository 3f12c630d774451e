// The memory check jobs make before they start (host/runtime/memory_budget.hpp, issue 16 case 4).
#include <catch2/catch.hpp>

#include <cstdlib>

#include <opencv2/imgcodecs.hpp>

#include "host/core/errors.hpp"
#include "host/runtime/memory_budget.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
DeviceInfo deviceWith(const std::string& name, uint64_t memory, uint64_t largest) {
  DeviceInfo d;
  d.name = name;
  d.globalMemory = memory;
  d.maxAllocation = largest;
  return d;
}

std::string refusal(const MemoryNeed& need, const std::vector<DeviceInfo>& devices, int cpu, uint64_t room) {
  try {
    requireMemory(need, devices, cpu, room, "available on this host");
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("memory check: a need beyond a device's buffer, its memory or the host's room is refused", "[memory]") {
  const uint64_t G = 1000000000;
  MemoryNeed need{"texture", "--tile 2048 and 512x512 frames", 7 * G, 2 * G};
  const DeviceInfo big = deviceWith("big", 80 * G, 20 * G), small = deviceWith("small", 6 * G, 1 * G);
  CHECK(refusal(need, {big}, 0, 8 * G).empty());
  CHECK(refusal(need, {big, big}, 0, 15 * G).empty());

  const std::string buffer = refusal(need, {big, small}, 0, 100 * G);
  CHECK_THAT(buffer, Catch::StartsWith("texture: --tile 2048 and 512x512 frames need about 2.0 GB in one buffer") &&
                         Catch::Contains("small allows 1.0 GB"));
  need.largestBuffer = G / 2;
  CHECK_THAT(refusal(need, {small}, 0, 100 * G), Catch::Contains("7.0 GB on small, which has 6.0 GB"));
  const std::string host = refusal(need, {big, big}, 0, 10 * G);
  CHECK_THAT(host, Catch::Contains("14.0 GB (7.0 GB for each of 2 workers), and 10.0 GB is available on this host") &&
                       Catch::Contains("fewer --devices"));
  // Threads on the host count the same.
  CHECK_THAT(refusal(need, {}, 3, 20 * G), Catch::Contains("21.0 GB (7.0 GB for each of 3 workers)"));
  // A device that says nothing of its limits is not held to them.
  need.largestBuffer = 100 * G;
  CHECK(refusal(need, {deviceWith("quiet", 0, 0)}, 0, 8 * G).empty());
}

TEST_CASE("memory check: TUV_MEMORY_LIMIT bounds the host's room, and a bad value is refused", "[memory][bad-input]") {
  const char* before = std::getenv("TUV_MEMORY_LIMIT");
  const std::string saved = before ? before : "";
  std::string source;
  ::setenv("TUV_MEMORY_LIMIT", "1.5G", 1);
  CHECK(hostMemoryAvailable(&source) == 1500000000);
  CHECK(source == "allowed by TUV_MEMORY_LIMIT");
  ::setenv("TUV_MEMORY_LIMIT", "300M", 1);
  CHECK(hostMemoryAvailable() == 300000000);
  ::setenv("TUV_MEMORY_LIMIT", "100000G", 1);  // beyond the host: the host's own room
  CHECK(hostMemoryAvailable(&source) < uint64_t(1e18));
  CHECK(source != "allowed by TUV_MEMORY_LIMIT");
  for (const char* bad : {"abc", "-1G", "0", "nan", "8T", "12 G", "inf", "1e30"}) {
    INFO(bad);
    ::setenv("TUV_MEMORY_LIMIT", bad, 1);
    CHECK_THROWS_WITH(hostMemoryAvailable(), Catch::StartsWith(std::string("TUV_MEMORY_LIMIT=") + bad));
  }
  if (before)
    ::setenv("TUV_MEMORY_LIMIT", saved.c_str(), 1);
  else
    ::unsetenv("TUV_MEMORY_LIMIT");
}

TEST_CASE("texture, optimize, relocate, extend and render refuse a job too big for memory before writing anything",
          "[memory][bad-input]") {
  const fs::path dir = freshDir("memory_refused");
  const fs::path seq = makeSynth(dir / "seq", 2, 64, 16);
  const std::string in = "--frames " + (seq / "frames").string() + " --iuv " + (seq / "iuv").string();
  // A 1024-texel tile is 25.2 M texels: over a 1 GB limit for these jobs, each its own way.
  cv::imwrite((dir / "atlas.png").string(), cv::Mat(6 * 1024, 4 * 1024, CV_8UC3, cv::Scalar::all(90)));
  const std::vector<std::pair<std::string, std::string>> jobs{
      {"texture " + in + " --tile 1024", "1G"},
      {"optimize " + in + " --tile 1024", "1G"},
      {"relocate " + in + " --tile 1024", "1G"},
      {"extend " + in + " --tile 1024", "50M"},
      {"render --iuv " + (seq / "iuv").string() + " --texture " + (dir / "atlas.png").string(), "500M"}};
  for (const auto& [job, limit] : jobs) {
    const fs::path out = dir / ("out" + std::to_string(&job - &jobs[0].first));
    const CommandResult r = runTuv(job + " --out " + out.string(), "TUV_MEMORY_LIMIT=" + limit);
    INFO(job << "\n" << r.output);
    CHECK(r.exitCode == 2);
    CHECK_THAT(r.output, Catch::StartsWith("tuv: error: ") &&
                             Catch::Contains("--tile 1024 and 64x64 frames need about") &&
                             Catch::Contains("allowed by TUV_MEMORY_LIMIT"));
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(out));
  }
  // The parameters that drove memory or time without bound (the cases) have ranges.
  for (const char* flags : {"extend --tile 100000", "extend --free-texels 100000", "texture --tile 4096",
                            "relocate --smoothing 1000", "relocate --flow-smoothing 1e6"}) {
    const std::string flag = std::string(flags).substr(std::string(flags).find(' ') + 1);
    const CommandResult r = runTuv(std::string(flags) + " " + in + " --out " + (dir / "bounded").string());
    INFO(r.output);
    CHECK(r.exitCode == 2);
    CHECK_THAT(r.output, Catch::Contains(flag.substr(0, flag.find(' ')) + ": must be"));
    CHECK_FALSE(fs::exists(dir / "bounded"));
  }
  // The same jobs at the default tile fit.
  CHECK(runTuv("texture " + in + " --tile 16 --out " + (dir / "fits").string(), "TUV_MEMORY_LIMIT=1G").exitCode == 0);
}
