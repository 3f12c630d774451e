// The record of finished outputs (host/io/finished_outputs.hpp): a frame counts as done only while
// every file recorded with it is as it was written.
#include <catch2/catch.hpp>

#include <fstream>
#include <thread>

#include "host/core/errors.hpp"
#include "host/io/finished_outputs.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
void writeBytes(const fs::path& file, const std::string& bytes) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << bytes;
}

// Frame `name`: NAME.npy (its marker) and png/NAME.png, recorded.
fs::path finishFrame(const fs::path& dir, const std::string& name) {
  writeBytes(dir / "png" / (name + ".png"), "picture of " + name);
  writeBytes(dir / (name + ".npy"), std::string(3000, 'x') + name);
  FinishedOutputs::record(dir, dir / (name + ".npy"), {dir / "png" / (name + ".png")});
  return dir / (name + ".npy");
}
}  // namespace

TEST_CASE("finished outputs: a recorded frame is finished until one of its files is damaged", "[finished]") {
  const fs::path dir = freshDir("finished_record");
  const fs::path a = finishFrame(dir, "frame0"), b = finishFrame(dir, "frame1"), c = finishFrame(dir, "frame2");
  const fs::path d = finishFrame(dir, "frame3");
  writeBytes(dir / "frame4.npy", "written, never recorded");
  CHECK(FinishedOutputs(dir).finished(a));
  CHECK(FinishedOutputs(dir).damaged().empty());

  fs::resize_file(b, 100);                           // truncated
  writeBytes(c, std::string(3000, 'x') + "frameX");  // same size, other bytes
  writeBytes(dir / "png" / "frame3.png", "");        // a companion emptied
  const FinishedOutputs now(dir);
  CHECK(now.finished(a));
  CHECK(now.finished(a, {dir / "png" / "frame0.png"}));
  CHECK_FALSE(now.finished(a, {dir / "png" / "frame0_more.png"}));  // asked for, never made with it
  CHECK_FALSE(now.finished(b));
  CHECK_FALSE(now.finished(c));
  CHECK_FALSE(now.finished(d));
  CHECK_FALSE(now.finished(dir / "frame4.npy"));  // no record
  CHECK_FALSE(now.finished(dir / "frame9.npy"));  // nothing there
  CHECK(now.damaged().size() == 3);

  // Made again and recorded again: the last record counts.
  finishFrame(dir, "frame1");
  CHECK(FinishedOutputs(dir).finished(b));
}

TEST_CASE("finished outputs: a record cut short or garbled counts nothing it cannot read", "[finished][bad-input]") {
  const fs::path dir = freshDir("finished_garbled");
  const fs::path a = finishFrame(dir, "frame0");
  const fs::path b = finishFrame(dir, "frame1");
  const fs::path log = dir / ".tuv-finished.jsonl";
  std::string text;
  {
    std::ifstream in(log);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  // The second line cut in half (a kill mid-write), then garbage and a line of the wrong shape.
  const size_t second = text.find('\n') + 1;
  writeBytes(log, text.substr(0, second) + text.substr(second, 20) + "\n\x01\x02 not json\n{\"frame\":3}\n");
  const FinishedOutputs record(dir);
  CHECK(record.finished(a));
  CHECK_FALSE(record.finished(b));
  writeBytes(log, std::string("\0\0\0", 3));
  CHECK_FALSE(FinishedOutputs(dir).finished(a));
}

TEST_CASE("finished outputs: frames recorded from several threads at once are all kept", "[finished]") {
  const fs::path dir = freshDir("finished_threads");
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int k = 0; k < 25; ++k) finishFrame(dir, "frame" + std::to_string(t * 25 + k));
    });
  for (auto& t : threads) t.join();
  const FinishedOutputs record(dir);
  for (int i = 0; i < 100; ++i) CHECK(record.finished(dir / ("frame" + std::to_string(i) + ".npy")));
}

TEST_CASE("finished outputs: a file outside the folder cannot be recorded", "[finished][bad-input]") {
  const fs::path dir = freshDir("finished_outside");
  writeBytes(dir / "elsewhere" / "x.npy", "x");
  CHECK_THROWS_AS(FinishedOutputs::record(dir / "out", dir / "elsewhere" / "x.npy"), Error);
}
