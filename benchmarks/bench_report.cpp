#include "benchmarks/bench_report.hpp"

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace tuv::bench {

namespace {
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  explicit SummaryReporter(const std::function<void(const RunSeconds&)>& summary) : summary_(summary) {}
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if ((r.run_type == Run::RT_Iteration || median) && r.iterations > 0 && !r.error_occurred)
        seconds_[r.run_name.str()] = r.real_accumulated_time / r.iterations;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    summary_(seconds_);
  }

 private:
  std::function<void(const RunSeconds&)> summary_;
  RunSeconds seconds_;
};
}  // namespace

double pythonReference(const std::string& script, const std::string& arguments, const std::string& key) {
  const std::string cmd =
      "/usr/bin/python3 " + std::string(TUV_SOURCE_DIR) + "/benchmarks/reference/" + script + " " + arguments + " 2>&1";
  const std::string format = key + " %lf";
  double value = -1;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  char line[512];
  while (pipe && fgets(line, sizeof line, pipe.get()))
    if (std::sscanf(line, format.c_str(), &value) != 1 && std::string(line).find("Error") != std::string::npos)
      std::fprintf(stderr, "%s: %s", script.c_str(), line);
  return value;
}

int runBenchmarks(int argc, char** argv, const std::function<void(const RunSeconds&)>& summary) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  bool console = true;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--benchmark_format=", 0) == 0 &&
        std::string(argv[i]) != "--benchmark_format=console")
      console = false;
  SummaryReporter reporter(summary);
  benchmark::RunSpecifiedBenchmarks(console ? &reporter : nullptr);
  benchmark::Shutdown();
  return 0;
}

}  // namespace tuv::bench
