#include "tests/helpers.hpp"

#include "host/core/files.hpp"
#include "host/pipeline/synth_job.hpp"
#include "tests/support/device_fixture.hpp"

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <memory>

namespace tuv::test {

std::map<std::string, std::string> allFiles(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = readFile(e.path());
  return files;
}

fs::path makeSynth(const fs::path& out, int frames, int size, int tile) {
  SynthJob synth;
  synth.params.frames = frames;
  synth.params.width = synth.params.height = size;
  synth.params.tile = tile;
  synth.out = out;
  synth.quiet = true;
  runSynth(synth);
  return out;
}

fs::path freshDir(const std::string& name) {
  // Under the build folder, wherever the tests are run from.
  const fs::path dir = fs::path(TUV_BINARY).parent_path() / "test-output" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

fs::path dataDir() {
  if (const char* d = std::getenv("TUV_DATA"); d && *d) return fs::exists(d) ? fs::path(d) : fs::path();
  const fs::path p = fs::path(TUV_SOURCE_DIR) / ".." / "shared" / "data";
  return fs::exists(p) ? fs::canonical(p) : fs::path();
}

Device& testDevice(int which) { return support::fixtureDevice("all", which); }
size_t testDeviceCount() { return support::fixtureDeviceCount("all"); }

double maxAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  CV_Assert(a.size() == b.size() && a.type() == b.type());
  return cv::norm(a, b, cv::NORM_INF);
}

CommandResult runTuv(const std::string& args, const std::string& env) {
  return runShell(env + (env.empty() ? "" : " ") + std::string(TUV_BINARY) + " " + args);
}

CommandResult runShell(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  CommandResult r{-1, ""};
  if (!pipe) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe.get())) > 0) r.output.append(buf.data(), n);
  const int status = pclose(pipe.release());
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace tuv::test
