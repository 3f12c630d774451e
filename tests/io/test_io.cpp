// File formats, frame sequences, masks and name pairing (host/io).
#include <catch2/catch.hpp>

#include <chrono>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <sys/wait.h>
#include <unistd.h>
#include "host/core/errors.hpp"
#include "host/core/files.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
bool sameUv(const UvMap& a, const UvMap& b) {
  return a.size() == b.size() && cv::countNonZero(a.part != b.part) == 0 && cv::norm(a.uv, b.uv, cv::NORM_INF) == 0;
}

void writeBytes(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

std::string python() { return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : ""; }

int shell(const std::string& cmd) { return std::system(cmd.c_str()); }
}  // namespace

TEST_CASE("DensePose IUV PNG round-trips with B = I, G = U, R = V", "[io]") {
  const fs::path dir = freshDir("iuv_png");
  std::mt19937 rng(10);
  const UvMap uv = randomUvMap(37, 29, 24, 0.6, rng);
  writeIuvPng(dir / "a_IUV.png", uv);
  const UvMap back = readIuvPng(dir / "a_IUV.png");
  // 8 bits: within half a step of the original, and exact from then on.
  CHECK(cv::countNonZero(back.part != uv.part) == 0);
  CHECK(cv::norm(back.uv, uv.uv, cv::NORM_INF) <= 0.5 / 255 + 1e-6);
  writeIuvPng(dir / "b_IUV.png", back);
  CHECK(sameUv(readIuvPng(dir / "b_IUV.png"), back));
  // Channel order on disk.
  const cv::Mat raw = cv::imread((dir / "a_IUV.png").string(), cv::IMREAD_UNCHANGED);
  for (int y = 0; y < uv.height(); ++y)
    for (int x = 0; x < uv.width(); ++x)
      if (uv.valid(y, x)) {
        const cv::Vec3b p = raw.at<cv::Vec3b>(y, x);
        REQUIRE(p[0] == uv.part.at<uint8_t>(y, x));
        REQUIRE(p[1] == std::lround(back.uv.at<cv::Vec2f>(y, x)[0] * 255));
        REQUIRE(p[2] == std::lround(back.uv.at<cv::Vec2f>(y, x)[1] * 255));
      }
}

TEST_CASE("lossless .npy round-trips exactly and numpy opens it in one line", "[io]") {
  const fs::path dir = freshDir("iuv_npy");
  std::mt19937 rng(11);
  const UvMap uv = randomUvMap(41, 23, 24, 0.7, rng);
  writeIuvNpy(dir / "f.npy", uv);
  CHECK(sameUv(readIuvNpy(dir / "f.npy"), uv));
  if (python().empty()) {
    WARN("skipped the numpy check: no /usr/bin/python3");
    return;
  }
  // numpy reads ours; we read numpy's.
  int y = 0, x = 0;
  while (!uv.valid(y, x)) ++x;
  const cv::Vec2f t = uv.uv.at<cv::Vec2f>(y, x);
  const std::string check = python() + " -c \"import numpy as np; a = np.load('" + (dir / "f.npy").string() +
                            "'); assert a.shape == (23, 41, 3) and a.dtype == np.float32; assert a[" +
                            std::to_string(y) + "," + std::to_string(x) +
                            ",0] == " + std::to_string(uv.part.at<uint8_t>(y, x)) + "; assert abs(a[" +
                            std::to_string(y) + "," + std::to_string(x) + ",1] - " + std::to_string(t[0]) +
                            ") < 1e-6; np.save('" + (dir / "py.npy").string() + "', a)\"";
  if (shell(python() + " -c 'import numpy' 2>/dev/null") != 0) {
    WARN("skipped the numpy check: numpy not installed for /usr/bin/python3");
    return;
  }
  REQUIRE(shell(check) == 0);
  CHECK(sameUv(readIuvNpy(dir / "py.npy"), uv));
}

TEST_CASE("bad IUV files give an error naming the file and the problem", "[io][bad-input]") {
  const fs::path dir = freshDir("iuv_bad");
  std::mt19937 rng(12);
  const UvMap uv = randomUvMap(8, 6, 24, 1.0, rng);
  writeIuvNpy(dir / "good.npy", uv);
  const std::string good = readFile(dir / "good.npy");
  auto expectError = [&](const fs::path& p, const std::string& what) {
    try {
      readIuv(p);
      FAIL("no error for " << p);
    } catch (const InputError& e) {
      CHECK_THAT(e.what(), Catch::Contains(p.string()) && Catch::Contains(what));
    }
  };
  writeBytes(dir / "truncated.npy", good.substr(0, good.size() - 7));
  expectError(dir / "truncated.npy", "truncated");
  writeBytes(dir / "junk.npy", "hello");
  expectError(dir / "junk.npy", "not a .npy");
  std::string f8 = good;
  f8.replace(f8.find("<f4"), 3, "<f8");
  writeBytes(dir / "f8.npy", f8);
  expectError(dir / "f8.npy", "float32");
  std::string shape = good;
  shape.replace(shape.find("(6, 8, 3)"), 9, "(6, 12, 2)");
  writeBytes(dir / "shape.npy", shape);
  expectError(dir / "shape.npy", "(H, W, 3)");
  UvMap big = uv.clone();
  big.part.at<uint8_t>(2, 3) = 25;
  writeIuvNpy(dir / "part.npy", big);
  expectError(dir / "part.npy", "above 24");
  writeIuvPng(dir / "part.png", big);
  expectError(dir / "part.png", "above 24");
  cv::imwrite((dir / "rgba.png").string(), cv::Mat(4, 4, CV_8UC4, cv::Scalar::all(1)));
  expectError(dir / "rgba.png", "3 channels");
  const std::string png = readFile(dir / "part.png");
  writeBytes(dir / "cut.png", png.substr(0, png.size() / 2));
  expectError(dir / "cut.png", "cannot decode");
  expectError(dir / "missing.png", "no such file");
}

TEST_CASE("frame names sort naturally and pair with IUV files by name", "[io]") {
  std::vector<fs::path> names = {"frame10.png", "frame2.png", "frame1.png", "frame100.png", "a.png", "frame02.png"};
  naturalSort(names);
  std::vector<std::string> got;
  for (auto& n : names) got.push_back(n.string());
  CHECK(got ==
        std::vector<std::string>{"a.png", "frame1.png", "frame2.png", "frame02.png", "frame10.png", "frame100.png"});
  CHECK(naturalLess("x9_b", "x10_a"));
  CHECK_FALSE(naturalLess("x10", "x10"));
  CHECK(frameKey("dir/frame12_IUV.png") == "frame12");
  CHECK(frameKey("frame12_iuv.npy") == "frame12");
  CHECK(frameKey("frame12.npy") == "frame12");

  const fs::path dir = freshDir("pairing");
  fs::create_directories(dir / "iuv");
  std::mt19937 rng(13);
  const UvMap uv = randomUvMap(4, 4, 24, 1.0, rng);
  writeIuvPng(dir / "iuv" / "frame1_IUV.png", uv);
  writeIuvPng(dir / "iuv" / "frame2_IUV.png", uv);
  writeIuvNpy(dir / "iuv" / "frame2.npy", uv);  // the lossless file wins
  const auto paired = pairIuvFiles({"frame1", "frame2"}, dir / "iuv");
  CHECK(paired[0].filename() == "frame1_IUV.png");
  CHECK(paired[1].filename() == "frame2.npy");
  CHECK_THROWS_WITH(pairIuvFiles({"frame1", "frame3"}, dir / "iuv"), Catch::Contains("no IUV for frame frame3"));
  // Listed without frames (tuv infer, tryon): one file a frame, the same one (issue 39, 8: a
  // folder with both was read twice).
  const auto listed = listIuvFiles(dir / "iuv");
  REQUIRE(listed.size() == 2);
  CHECK(listed[0].filename() == "frame1_IUV.png");
  CHECK(listed[1].filename() == "frame2.npy");
}

TEST_CASE("frame sequences: folders, videos, single images, and empty folders", "[io]") {
  const fs::path dir = freshDir("frames");
  fs::create_directories(dir / "seq");
  fs::create_directories(dir / "empty");
  for (int i : {10, 2, 1})
    cv::imwrite((dir / "seq" / ("f" + std::to_string(i) + ".png")).string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(i)));
  const FrameSequence seq = FrameSequence::open(dir / "seq");
  CHECK(seq.names() == std::vector<std::string>{"f1", "f2", "f10"});
  CHECK(seq.read(2).at<cv::Vec3b>(0, 0)[0] == 10);
  CHECK_THROWS_WITH(FrameSequence::open(dir / "empty"), Catch::Contains("holds no frames"));
  CHECK_THROWS_WITH(FrameSequence::open(dir / "nope"), Catch::Contains("no such file"));
  // A video, through OpenCV.
  cv::VideoWriter w((dir / "clip.mp4").string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 10, {64, 48});
  REQUIRE(w.isOpened());
  for (int i = 0; i < 5; ++i) w.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * i, 100, 200)));
  w.release();
  const FrameSequence video = FrameSequence::open(dir / "clip.mp4");
  CHECK(video.size() == 5);
  CHECK(video.read(4).size() == cv::Size(64, 48));
  CHECK(FrameSequence::open(dir / "seq" / "f2.png").names() == std::vector<std::string>{"f2"});
}

TEST_CASE("masks from the alpha channel, a mask folder and a white backdrop", "[io][data]") {
  TUV_REQUIRE_DATA(data);
  // Alpha: the official sample.
  const fs::path img = data / "temporaluv-sample" / "setup_densepose" / "img.png";
  const cv::Mat rgba = cv::imread(img.string(), cv::IMREAD_UNCHANGED);
  cv::Mat alpha;
  cv::extractChannel(rgba, alpha, 3);
  const cv::Mat fromAlpha = computeMask(rgba, "img", img.string(), MaskOptions{});
  CHECK(cv::countNonZero(fromAlpha != (alpha > 0)) == 0);
  CHECK(cv::countNonZero(fromAlpha) == 129314);

  // Mask folder: paired by name, nonzero = foreground, size checked.
  const fs::path dir = freshDir("masks");
  cv::imwrite((dir / "img.png").string(), alpha);
  MaskOptions folder;
  folder.folder = dir;
  CHECK(cv::countNonZero(computeMask(rgba, "img", img.string(), folder) != (alpha > 0)) == 0);
  CHECK_THROWS_WITH(computeMask(rgba, "other", img.string(), folder), Catch::Contains("no mask for frame other"));
  cv::imwrite((dir / "small.png").string(), cv::Mat(10, 10, CV_8UC1, cv::Scalar(255)));
  CHECK_THROWS_WITH(computeMask(rgba, "small", img.string(), folder), Catch::Contains("but its frame is"));

  // White backdrop: the UBC clip. DensePose's body support must lie inside the mask, and the
  // dress, which flares beyond it, must be in the mask too.
  const fs::path ubc = data / "ubc-fashion-1";
  const FrameSequence frames = FrameSequence::open(ubc / "frames");
  REQUIRE(frames.size() == 371);
  for (size_t i : {size_t(0), size_t(100), size_t(370)}) {
    const cv::Mat frame = frames.read(i);
    const cv::Mat white = computeMask(frame, frames.name(i), frames.source(i), MaskOptions{"", "white"});
    const cv::Mat autoMask = computeMask(frame, frames.name(i), frames.source(i), MaskOptions{});
    CHECK(cv::countNonZero(white != autoMask) == 0);  // auto detects the white studio
    const UvMap uv = readIuv(ubc / "iuv" / (frames.name(i) + "_IUV.png"));
    const double support = uv.validCount();
    const double inside = cv::countNonZero((uv.part > 0) & white);
    INFO("frame " << frames.name(i) << ": mask " << cv::countNonZero(white) << " px, IUV " << support << " px, inside "
                  << inside);
    // DensePose spills a little past the silhouette along the thin legs (3 % in frame100).
    CHECK(inside / support >= 0.95);
    CHECK(cv::countNonZero(white.row(0)) == 0);      // the backdrop at the top is background
    CHECK(cv::countNonZero(white) > 1.1 * support);  // the dress beyond the body
    CHECK(cv::countNonZero(white) < 0.5 * frame.total());
  }
}

TEST_CASE("an output folder keeps the temporaries of a running writer and drops those of one that ended", "[io]") {
  // Shards of one job write into one folder at once: a shard starting up must not delete the
  // file another is writing.
  const fs::path dir = freshDir("temporaries");
  const fs::path live = temporaryFor(dir / "frame1.npy");  // this process: running
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);  // an ended process
  const std::string liveName = live.filename().string();
  const std::string deadName = ".tuv-tmp-" + std::to_string(child) + liveName.substr(liveName.find('~'));
  const std::string elsewhere = ".tuv-tmp-" + std::to_string(child) + "~another-machine~frame3.npy";
  const std::string abandoned = ".tuv-tmp-" + std::to_string(child) + "~another-machine~frame5.npy";
  for (const std::string& name : {liveName, deadName, elsewhere, abandoned, std::string(".tuv-tmp-123-frame4.npy")})
    writeFileAtomic(dir / name, "partial");
  fs::last_write_time(dir / abandoned, fs::file_time_type::clock::now() - std::chrono::hours(48));
  makeOutputFolder(dir);
  CHECK(fs::exists(live));
  CHECK_FALSE(fs::exists(dir / deadName));
  CHECK(fs::exists(dir / elsewhere));                        // another machine's writer may still be running
  CHECK_FALSE(fs::exists(dir / abandoned));                  // ... unless untouched for two days
  CHECK_FALSE(fs::exists(dir / ".tuv-tmp-123-frame4.npy"));  // an older build's name
}

TEST_CASE("a scratch folder is new, private and unguessable: never one that was there, never reached by a link",
          "[io][reliability]") {
  // Issue 39, 1: the DensePose reader's folder was /tmp/tuv-densepose-<pid>-<n>, mode 0777, and
  // one already there was emptied and used: another user could put a script or a link in it.
  const fs::path tmp = fs::temp_directory_path();
  std::vector<fs::path> planted;
  for (int n = 0; n < 4; ++n) {
    const fs::path p = tmp / ("tuv-scratch-test-" + std::to_string(::getpid()) + "-" + std::to_string(n));
    fs::create_directories(p);
    writeBytes(p / "densepose_dump.py", "print('not ours')");
    planted.push_back(p);
  }
  fs::path first;
  {
    ScratchFolder a("tuv-scratch-test"), b("tuv-scratch-test");
    first = a.path;
    CHECK(a.path != b.path);
    CHECK(a.path.parent_path() == tmp);
    for (const fs::path& p : planted) CHECK(a.path != p);
    CHECK(fs::is_directory(a.path));
    CHECK_FALSE(fs::is_symlink(a.path));
    CHECK(fs::is_empty(a.path));
    CHECK((fs::status(a.path).permissions() & fs::perms::all) == fs::perms::owner_all);
  }
  CHECK_FALSE(fs::exists(first));  // removed with the object
  for (const fs::path& p : planted) {
    CHECK(readFile(p / "densepose_dump.py") == "print('not ours')");  // untouched
    fs::remove_all(p);
  }
}
