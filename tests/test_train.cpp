// `tuv train` and `tuv infer` through the command line (host/pipeline/train_job.hpp,
// infer_job.hpp) on a small `tuv run --synth`: kill -9 then the same command gives the files of
// a run never stopped; another command into the same model folder, a run without relocation, a
// corrupt or foreign generator, a model.json that is not a model's and a bad flag are refused in
// one line with nothing overwritten; inference on IUVs of another size than training only changes
// the tiling, and its shards together write what one run writes.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "host/core/files.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/networks/input_map.hpp"
#include "host/nn/checkpoint.hpp"
#include "host/pipeline/train_job.hpp"
#include "host/texture/render.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
// A finished 6-frame synthetic run of 96 x 96 frames (made once per test process, in a folder
// of the test's own: ctest runs the tests in parallel).
fs::path smallRun() {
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
std::string tinyFlags() {
  return " --channels 8 --blocks 1 --kernel 3 --d-channels 8 --d-blocks 2 --triplets 2 --crop 16 --phase1 4"
         " --phase2 2 --phase3 3 --rate 1e-3 --phase3-rate 1e-4 --image-gradient-floor 0.01 --log-every 1"
         " --checkpoint-every 2 --sample-every 3";
}
bool oneLine(const CommandResult& r) { return std::count(r.output.begin(), r.output.end(), '\n') == 1; }
std::string trainArgs(const fs::path& model) {
  return "train --run " + smallRun().string() + " --out " + model.string() + tinyFlags();
}
}  // namespace

TEST_CASE("tuv train: killed with -9, the same command ends with the files of a run never stopped", "[train]") {
  const fs::path dir = freshDir("train_kill");
  const CommandResult straight = runTuv(trainArgs(dir / "straight"));
  REQUIRE(straight.exitCode == 0);
  // The first line says what is trained, with the flags' values over the preset's.
  CHECK_THAT(straight.output, Catch::Contains("train: v3, cpu preset: G 8 channels x 1 blocks, 3x3 kernels; 2 "
                                              "triplets of 16x16 crops; 6 frames of "));
  CHECK_THAT(straight.output, Catch::Contains("9 steps (4 + 2 + 3) -> "));
  // Then each step's losses (the three smoothness terms as the paper's one), steps/s and the ETA.
  CHECK_THAT(straight.output, Catch::Contains("train: step 1/9 phase 1 l2 ") && Catch::Contains(" smooth ") &&
                                  Catch::Contains(" gan_t ") && Catch::Contains("steps/s  ETA "));

  const pid_t pid = fork();
  if (pid == 0) {
    setenv("TUV_TEST_STEP_DELAY_MS", "150", 1);
    const std::string cmd =
        "exec " + std::string(TUV_BINARY) + " " + trainArgs(dir / "killed") + " --quiet 2>/dev/null";
    execl("/bin/sh", "sh", "-c", cmd.c_str(), nullptr);
    _exit(127);
  }
  const fs::path checkpoint = dir / "killed" / "checkpoints" / "step-00000004.safetensors";
  for (int i = 0; i < 3000 && !fs::exists(checkpoint); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  REQUIRE(fs::exists(checkpoint));
  CHECK_FALSE(fs::exists(dir / "killed" / "generator.safetensors"));  // killed before the end

  const CommandResult resumed = runTuv(trainArgs(dir / "killed"));
  REQUIRE(resumed.exitCode == 0);
  CHECK_THAT(resumed.output, Catch::Contains("resuming from") && Catch::Contains("step 4"));
  for (const char* file : {"generator.safetensors", "loss.csv", "model.json", "checkpoints/step-00000009.safetensors",
                           "samples/step-00000009.png"}) {
    INFO(file);
    CHECK(readFile(dir / "killed" / file) == readFile(dir / "straight" / file));
  }
  const CommandResult again = runTuv(trainArgs(dir / "killed"));
  CHECK(again.exitCode == 0);
  CHECK_THAT(again.output, Catch::Contains("nothing to do"));

  // A loss.csv damaged before a resume (issue 39, 9): rows doubled (as two writers made them) and
  // garbage are left out, and rows lost are said, not lost silently.
  auto resumeWith = [&](const std::string& losses) {
    fs::remove(dir / "killed" / "generator.safetensors");
    fs::remove(dir / "killed" / "checkpoints" / "step-00000009.safetensors");  // resumes from step 8
    writeFileAtomic(dir / "killed" / "loss.csv", losses);
    if (losses.empty()) fs::remove(dir / "killed" / "loss.csv");
    return runTuv(trainArgs(dir / "killed"));
  };
  const std::string full = readFile(dir / "straight" / "loss.csv");
  const std::string header = full.substr(0, full.find('\n') + 1), rows = full.substr(header.size());
  const CommandResult doubled = resumeWith(header + rows + "garbage,,,\n" + rows);
  CHECK(doubled.exitCode == 0);
  CHECK_THAT(doubled.output, !Catch::Contains("warning"));
  CHECK(readFile(dir / "killed" / "loss.csv") == full);
  const std::string twoRows = header + rows.substr(0, rows.find('\n', rows.find('\n') + 1) + 1);
  const CommandResult cut = resumeWith(twoRows);
  CHECK(cut.exitCode == 0);
  CHECK_THAT(cut.output, Catch::Contains("loss.csv held 2 of the 8 loss rows up to step 8"));
  const CommandResult deleted = resumeWith("");
  CHECK_THAT(deleted.output, Catch::Contains("held 0 of the 8 loss rows"));
}

namespace {
// The part skip, the person crops and the context (its mean base, the residual's temporal L2) go
// into the model; a model from before them had none of them (nor --input nor --input-map), and is
// read so.
void checkOlderModelsReadAsTrained(const fs::path& model, const fs::path& oldModel) {
  CHECK(readTrainedModel(model).options.generatorShape().partSkip == 6);
  fs::copy(model, oldModel, fs::copy_options::recursive);
  nlohmann::json old = nlohmann::json::parse(readFile(model / "model.json"));
  old["options"].erase("part_skip");
  old["options"].erase("input");        // and before --input: G saw the one-hot parts
  old["options"].erase("input_map");    // and before --input-map: no map
  old["options"].erase("crop_person");  // and before --crop-person: the official's uniform crops
  for (const char* key : {"context", "uv_base", "temporal_l2_of"}) old["options"].erase(key);  // one frame in
  writeFileAtomic(oldModel / "model.json", old.dump(2));
  CHECK(readTrainedModel(oldModel).options.generatorShape().partSkip == 0);
  CHECK(readTrainedModel(oldModel).options.generatorShape().partsIn);
  CHECK(readTrainedModel(oldModel).inputMap.identity());
  CHECK(readTrainedModel(oldModel).options.cropPerson == 0);
  CHECK(readTrainedModel(model).options.cropPerson == 0.3);
  const TrainOptions now = readTrainedModel(model).options, then = readTrainedModel(oldModel).options;
  CHECK((now.context == 2 && now.generatorShape().meanBase && now.weights.temporalL2OfResidual));
  CHECK((then.context == 0 && !then.generatorShape().meanBase && !then.weights.temporalL2OfResidual));
}
}  // namespace

TEST_CASE("tuv infer: P^g for every raw IUV, any size, from the trained generator", "[train]") {
  const fs::path dir = freshDir("train_infer");
  REQUIRE(runTuv(trainArgs(dir / "model") + " --quiet").exitCode == 0);
  const CommandResult r = runTuv("infer --model " + (dir / "model").string() + " --iuv " +
                                 (smallRun() / "synth" / "iuv").string() + " --out " + (dir / "pg").string());
  REQUIRE(r.exitCode == 0);
  for (int i = 0; i < 6; ++i) {
    const UvMap m = readIuvNpy(dir / "pg" / ("frame" + std::to_string(i) + ".npy"));
    CHECK(m.width() == 96);
  }
  checkOlderModelsReadAsTrained(dir / "model", dir / "old_model");
  // With the frames, their masks are the silhouette: a body part in every person pixel, none outside.
  const fs::path frames = smallRun() / "synth" / "frames";
  const CommandResult masked =
      runTuv("infer --model " + (dir / "model").string() + " --iuv " + (smallRun() / "synth" / "iuv").string() +
             " --frames " + frames.string() + " --out " + (dir / "pg_masked").string());
  REQUIRE(masked.exitCode == 0);
  for (int i = 0; i < 6; ++i) {
    const std::string name = "frame" + std::to_string(i);
    const cv::Mat person = computeMask(FrameSequence::open(frames / (name + ".png")).read(0), name, name, {});
    const UvMap m = readIuvNpy(dir / "pg_masked" / (name + ".npy"));
    CHECK(cv::countNonZero(person) > 0);
    CHECK(cv::countNonZero((m.part > 0) != (person > 0)) == 0);
  }
  // Frames larger than the training's: only the tiling changes.
  UvMap big(150, 120);
  big.part.setTo(2);
  big.uv.setTo(cv::Scalar(0.3, 0.6));
  makeOutputFolder(dir / "big");
  writeIuvNpy(dir / "big" / "wide.npy", big);
  const CommandResult wide = runTuv("infer --model " + (dir / "model").string() + " --iuv " + (dir / "big").string() +
                                    " --out " + (dir / "pg_big").string() + " --tile-pixels 1024");
  REQUIRE(wide.exitCode == 0);
  CHECK(readIuvNpy(dir / "pg_big" / "wide.npy").width() == 150);

  // Try-on: P^g of the poses, then the atlas through it, head and hands from the frames.
  const std::string tryon = "tryon --model " + (dir / "model").string() + " --iuv " +
                            (smallRun() / "synth" / "iuv").string() + " --texture " +
                            (smallRun() / "relocate" / "texture" / "texture.png").string();
  const CommandResult video = runTuv(tryon + " --frames " + (smallRun() / "synth" / "frames").string() +
                                     " --keep-parts head,hands --out " + (dir / "tryon.mp4").string());
  REQUIRE(video.exitCode == 0);
  CHECK(fs::file_size(dir / "tryon.mp4") > 0);
  {  // Where the driving raw IUV has the head or hands, and in the hair around the head, the
     // try-on shows the driving frame as it is.
    const cv::Mat shown = cv::imread((dir / "tryon_frames" / "frame3.png").string());
    const cv::Mat frame = cv::imread((smallRun() / "synth" / "frames" / "frame3.png").string());
    const cv::Mat driving = readIuv(smallRun() / "synth" / "iuv" / "frame3_IUV.png").part;
    const cv::Mat kept =
        drivingKeptPixels(driving, readIuvNpy(dir / "tryon_uv" / "frame3.npy").part, parsePartList("head,hands"));
    REQUIRE(cv::countNonZero(kept & (driving == 23)) > 0);
    REQUIRE(cv::countNonZero(kept & (driving == 0)) > 0);  // hair
    cv::Mat diff;
    cv::absdiff(shown, frame, diff);
    cv::Mat differs;
    cv::reduce(diff.reshape(1, int(diff.total())), differs, 1, cv::REDUCE_MAX);
    CHECK(cv::countNonZero(differs.reshape(1, shown.rows) & kept) == 0);
  }
  // With the frames, G's output is bounded by their silhouette, as tuv infer --frames bounds it.
  CHECK(readFile(dir / "tryon_uv" / "frame3.npy") == readFile(dir / "pg_masked" / "frame3.npy"));
  const CommandResult generated = runTuv(tryon + " --frames " + (smallRun() / "synth" / "frames").string() +
                                         " --silhouette generated --out " + (dir / "t1.mp4").string());
  REQUIRE(generated.exitCode == 0);
  CHECK(readFile(dir / "t1_uv" / "frame3.npy") == readFile(dir / "pg" / "frame3.npy"));  // G's own part map
  // The same --out with other flags is refused, its P^g left as it was (it would be reused otherwise).
  const CommandResult rerun =
      runTuv(tryon + " --frames " + (smallRun() / "synth" / "frames").string() + " --out " + (dir / "t1.mp4").string());
  CHECK(rerun.exitCode == 2);
  CHECK_THAT(rerun.output, Catch::Contains("--silhouette"));
  CHECK(readFile(dir / "t1_uv" / "frame3.npy") == readFile(dir / "pg" / "frame3.npy"));
  const CommandResult noFrames = runTuv(tryon + " --keep-parts head --out " + (dir / "t2.mp4").string());
  CHECK(noFrames.exitCode == 2);
  CHECK_THAT(noFrames.output, Catch::Contains("--frames"));
  CHECK_FALSE(fs::exists(dir / "t2_uv"));
  const CommandResult noOutline = runTuv(tryon + " --silhouette frames --out " + (dir / "t3.mp4").string());
  CHECK(noOutline.exitCode == 2);
  CHECK_THAT(noOutline.output, Catch::Contains("--silhouette frames"));
  CHECK_FALSE(fs::exists(dir / "t3_uv"));

  // No frames at all: G's part map is the mask, black around it.
  REQUIRE(runTuv(tryon + " --out " + (dir / "t4.mp4").string()).exitCode == 0);
  CHECK(fs::file_size(dir / "t4.mp4") > 0);
  CHECK(readFile(dir / "t4_uv" / "frame3.npy") == readFile(dir / "pg" / "frame3.npy"));
  const cv::Mat alone = cv::imread((dir / "t4_frames" / "frame3.png").string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat generatedParts = readIuvNpy(dir / "pg" / "frame3.npy").part;
  REQUIRE(cv::countNonZero(generatedParts) > 0);
  CHECK(cv::countNonZero(alone & (generatedParts == 0)) == 0);
  CHECK(cv::countNonZero(alone & (generatedParts > 0)) > 0);
}

TEST_CASE("tuv infer --shard: the shards together write the files of one unsharded run", "[train][cluster]") {
  // With temporal context (issue 41) a shard's first and last frames read their neighbours in the
  // other shard (for G's input and for the mean its U, V start from).
  const int context = GENERATE(0, 1);
  INFO("context " << context);
  const fs::path dir = freshDir("train_infer_shard_" + std::to_string(context));
  REQUIRE(runTuv(trainArgs(dir / "model") + " --context " + std::to_string(context) +
                 (context > 0 ? " --uv-base mean" : "") + " --quiet")
              .exitCode == 0);
  const std::string infer =
      "infer --model " + (dir / "model").string() + " --iuv " + (smallRun() / "synth" / "iuv").string() + " --out ";
  REQUIRE(runTuv(infer + (dir / "whole").string()).exitCode == 0);
  auto frames = [](const fs::path& folder) {
    size_t n = 0;
    for (int i = 0; i < 6; ++i) n += fs::exists(folder / ("frame" + std::to_string(i) + ".npy"));
    return n;
  };
  REQUIRE(runTuv(infer + (dir / "sharded").string() + " --shard 0/2").exitCode == 0);
  const size_t first = frames(dir / "sharded");
  CHECK(first > 0);
  CHECK(first < 6);  // the other shard's frames are not done
  REQUIRE(runTuv(infer + (dir / "sharded").string() + " --shard 1/2").exitCode == 0);
  REQUIRE(frames(dir / "sharded") == 6);
  for (int i = 0; i < 6; ++i) {
    const std::string name = "frame" + std::to_string(i) + ".npy";
    INFO(name);
    CHECK(readFile(dir / "sharded" / name) == readFile(dir / "whole" / name));
  }
}

TEST_CASE("tuv infer --temporal-mean: P^g is tuv smooth's mean of G's own frames, 0 gives those frames", "[train]") {
  const fs::path dir = freshDir("train_infer_mean");
  REQUIRE(runTuv(trainArgs(dir / "model") + " --variant v1 --quiet").exitCode == 0);
  const std::string infer =
      "infer --model " + (dir / "model").string() + " --iuv " + (smallRun() / "synth" / "iuv").string() + " --out ";
  REQUIRE(runTuv(infer + (dir / "steady").string()).exitCode == 0);  // --temporal-mean 2, the default
  REQUIRE(runTuv(infer + (dir / "alone").string() + " --temporal-mean 0").exitCode == 0);
  CHECK_FALSE(fs::exists(dir / "alone" / "generator"));
  fs::remove(dir / "steady" / "frame3.npy");  // made again from G's frames kept
  REQUIRE(runTuv(infer + (dir / "steady").string()).exitCode == 0);
  REQUIRE(runTuv("smooth --iuv " + (dir / "steady" / "generator").string() + " --out " + (dir / "smoothed").string() +
                 " --quiet")
              .exitCode == 0);
  int changed = 0;
  for (int i = 0; i < 6; ++i) {
    const std::string name = "frame" + std::to_string(i) + ".npy";
    INFO(name);
    CHECK(readFile(dir / "steady" / "generator" / name) == readFile(dir / "alone" / name));
    CHECK(readFile(dir / "steady" / name) == readFile(dir / "smoothed" / name));
    changed += readFile(dir / "steady" / name) != readFile(dir / "alone" / name);
  }
  CHECK(changed > 0);
  // A folder of G's frames made before --temporal-mean (its record lacks it) is refused under the
  // default, and taken with --temporal-mean 0, which is what it holds.
  nlohmann::json record = nlohmann::json::parse(readFile(dir / "alone" / ".tuv-flags.json"));
  record["flags"].erase("--temporal-mean");
  writeFileAtomic(dir / "alone" / ".tuv-flags.json", record.dump(2));
  const CommandResult older = runTuv(infer + (dir / "alone").string());
  CHECK(older.exitCode == 2);
  CHECK_THAT(older.output, Catch::Contains("--temporal-mean"));
  CHECK(runTuv(infer + (dir / "alone").string() + " --temporal-mean 0").exitCode == 0);
  const CommandResult bad = runTuv(infer + (dir / "bad").string() + " --temporal-mean -1");
  CHECK(bad.exitCode == 2);
  CHECK(oneLine(bad));
  CHECK_THAT(bad.output, Catch::Contains("--temporal-mean"));
  CHECK_FALSE(fs::exists(dir / "bad"));
}

TEST_CASE("tuv train --input uv: G sees the raw U, V alone (the SMPL-style input), and infer reads it so", "[train]") {
  const fs::path dir = freshDir("train_uv_input");
  REQUIRE(runTuv(trainArgs(dir / "model") + " --variant v1 --input uv --quiet").exitCode == 0);
  const nlohmann::json model = nlohmann::json::parse(readFile(dir / "model" / "model.json"));
  CHECK(model["options"]["input"] == "uv");
  CHECK(model["options"]["part_skip"] == 0);  // it adds the input's parts: none here
  // One chart instead of DensePose's parts (part 1 wherever there is one), the same U, V: G's
  // output cannot change, it never sees the parts.
  const fs::path raw = smallRun() / "synth" / "iuv";
  makeOutputFolder(dir / "one_chart");
  for (const fs::path& f : listIuvFiles(raw)) {
    UvMap m = readIuv(f);
    m.part.setTo(1, m.part > 0);
    writeIuvNpy(dir / "one_chart" / (f.stem().string() + ".npy"), m);
  }
  const std::string infer = "infer --model " + (dir / "model").string() + " --out ";
  REQUIRE(runTuv(infer + (dir / "pg").string() + " --iuv " + raw.string()).exitCode == 0);
  REQUIRE(runTuv(infer + (dir / "pg_one_chart").string() + " --iuv " + (dir / "one_chart").string()).exitCode == 0);
  for (int i = 0; i < 6; ++i) {
    const std::string name = "frame" + std::to_string(i) + ".npy";
    INFO(name);
    CHECK(readFile(dir / "pg" / name) == readFile(dir / "pg_one_chart" / name));
  }
}

TEST_CASE("tuv train --input-map: G learns from the raw U, V through the fitted map, and infer maps them so",
          "[train]") {
  const fs::path dir = freshDir("train_input_map");
  const std::string train = trainArgs(dir / "model") + " --variant v1 --input-map 2 --quiet";
  REQUIRE(runTuv(train).exitCode == 0);
  const nlohmann::json model = nlohmann::json::parse(readFile(dir / "model" / "model.json"));
  CHECK(model["options"]["input_map"] == 2);
  const UvInputMap map = UvInputMap::fromJson(model.at("input_map"), "model.json");
  CHECK(map.degree == 2);
  // The fit is the same every time: the same command finds the model done.
  const CommandResult again = runTuv(trainArgs(dir / "model") + " --variant v1 --input-map 2");
  CHECK(again.exitCode == 0);
  CHECK_THAT(again.output, Catch::Contains("nothing to do"));
  // A resumed run goes on with the folder's own map, not a new fit (another build may fit
  // other last bits): a map edited in model.json resumes, and stays.
  fs::copy(dir / "model", dir / "edited", fs::copy_options::recursive);
  fs::remove(dir / "edited" / "generator.safetensors");
  nlohmann::json edited = model;
  std::string part;
  for (size_t p = 0; p < 24 && part.empty(); ++p)
    if (!edited["input_map"]["coefficients"][p].empty()) {
      edited["input_map"]["coefficients"][p][0] = edited["input_map"]["coefficients"][p][0].get<double>() + 0.01;
      part = std::to_string(p + 1);
    }
  REQUIRE_FALSE(part.empty());
  writeFileAtomic(dir / "edited" / "model.json", edited.dump(2));
  const CommandResult resumed = runTuv(trainArgs(dir / "edited") + " --variant v1 --input-map 2");
  CHECK(resumed.exitCode == 0);
  CHECK_THAT(resumed.output, Catch::Contains("resuming from"));
  CHECK(nlohmann::json::parse(readFile(dir / "edited" / "model.json"))["input_map"] == edited["input_map"]);
  // infer on the raw IUV = infer without the map on the raw IUV mapped beforehand.
  fs::copy(dir / "model", dir / "unmapped", fs::copy_options::recursive);
  nlohmann::json unmapped = model;
  unmapped.erase("input_map");
  unmapped["options"]["input_map"] = 0;
  writeFileAtomic(dir / "unmapped" / "model.json", unmapped.dump(2));
  // ... and its generator says so too (a model.json edited alone is refused).
  Checkpoint weights = readCheckpoint(dir / "unmapped" / "generator.safetensors");
  weights.metadata["model"] = unmapped.dump();
  writeCheckpoint(dir / "unmapped" / "generator.safetensors", weights);
  const fs::path raw = smallRun() / "synth" / "iuv";
  makeOutputFolder(dir / "mapped_raw");
  size_t moved = 0;
  for (const fs::path& f : listIuvFiles(raw)) {
    const UvMap in = readIuv(f), mapped = map.apply(in);
    moved += cv::norm(mapped.uv, in.uv, cv::NORM_INF) > 1e-3;
    writeIuvNpy(dir / "mapped_raw" / (f.stem().string() + ".npy"), mapped);
  }
  CHECK(moved > 0);
  REQUIRE(
      runTuv("infer --model " + (dir / "model").string() + " --iuv " + raw.string() + " --out " + (dir / "pg").string())
          .exitCode == 0);
  REQUIRE(runTuv("infer --model " + (dir / "unmapped").string() + " --iuv " + (dir / "mapped_raw").string() +
                 " --out " + (dir / "pg_unmapped").string())
              .exitCode == 0);
  for (int i = 0; i < 6; ++i) {
    const std::string name = "frame" + std::to_string(i) + ".npy";
    INFO(name);
    CHECK(readFile(dir / "pg" / name) == readFile(dir / "pg_unmapped" / name));
  }
}

TEST_CASE("tuv train: bad input gets one line and nothing is overwritten", "[train][bad-input]") {
  const fs::path dir = freshDir("train_bad");

  // A run folder without relocation.
  fs::create_directories(dir / "norelocate");
  writeFileAtomic(dir / "norelocate" / "run.json", readFile(smallRun() / "run.json"));
  const CommandResult noRelocation =
      runTuv("train --run " + (dir / "norelocate").string() + " --out " + (dir / "m0").string() + tinyFlags());
  CHECK(noRelocation.exitCode == 1);
  CHECK(oneLine(noRelocation));
  CHECK_THAT(noRelocation.output, Catch::Contains("relocate") && Catch::Contains("missing"));
  CHECK_FALSE(fs::exists(dir / "m0"));

  // A crop larger than the frames (96 x 96): refused before the model folder is made, so that the
  // next train into it is not blocked by its model.json (issue 39, 9).
  std::string bigCropArgs = trainArgs(dir / "m1");
  bigCropArgs.replace(bigCropArgs.find("--crop 16"), 9, "--crop 256");
  const CommandResult bigCrop = runTuv(bigCropArgs);
  CHECK(bigCrop.exitCode == 2);
  CHECK(oneLine(bigCrop));
  CHECK_THAT(bigCrop.output, Catch::Contains("--crop 256") && Catch::Contains("96x96"));
  CHECK_FALSE(fs::exists(dir / "m1"));
  const CommandResult meanAlone = runTuv(trainArgs(dir / "mean") + " --context 0 --uv-base mean");
  CHECK(meanAlone.exitCode == 2);
  CHECK(oneLine(meanAlone));
  CHECK_THAT(meanAlone.output, Catch::Contains("--uv-base mean needs --context"));
  CHECK_FALSE(fs::exists(dir / "mean"));

  // Two trains into one model folder (issue 39, 6): each appended every loss row. This process
  // plays the first, holding the folder's writer lock; the second is refused, the folder kept.
  fs::create_directories(dir / "m3");
  {
    const FileLock first(dir / "m3" / ".tuv-writers.lock");
    const CommandResult second = runTuv(trainArgs(dir / "m3"));
    CHECK(second.exitCode == 2);
    CHECK(oneLine(second));
    CHECK_THAT(second.output, Catch::Contains("another `tuv train` is writing into it now"));
    CHECK_FALSE(fs::exists(dir / "m3" / "loss.csv"));
    CHECK_FALSE(fs::exists(dir / "m3" / "model.json"));
  }

  // Another command into a model folder: refused, the model kept.
  REQUIRE(runTuv(trainArgs(dir / "model") + " --quiet").exitCode == 0);
  const std::string generator = readFile(dir / "model" / "generator.safetensors");
  const CommandResult other = runTuv(trainArgs(dir / "model") + " --seed 7");
  CHECK(other.exitCode == 2);
  CHECK(oneLine(other));
  CHECK_THAT(other.output, Catch::Contains("--seed 1, not 7"));
  CHECK(readFile(dir / "model" / "generator.safetensors") == generator);
  const CommandResult otherPreset = runTuv(trainArgs(dir / "model") + " --preset paper");
  CHECK(otherPreset.exitCode == 2);
  CHECK(oneLine(otherPreset));
  CHECK_THAT(otherPreset.output, Catch::Contains("--preset \"cpu\", not \"paper\""));
  CHECK(readFile(dir / "model" / "generator.safetensors") == generator);

  // A folder from before an option resumes when the command gives what the code did then.
  fs::copy(dir / "model", dir / "older", fs::copy_options::recursive);
  fs::remove(dir / "older" / "generator.safetensors");
  nlohmann::json older = nlohmann::json::parse(readFile(dir / "older" / "model.json"));
  older["options"].erase("input");       // G saw the parts then, as --input iuv, the default
  older["options"].erase("part_skip");   // there was no part skip: 0
  older["options"].erase("decay_from");  // the rate was constant: the preset's 1
  older["options"].erase("input_map");   // no map: 0, the default
  writeFileAtomic(dir / "older" / "model.json", older.dump(2));
  const CommandResult skipped = runTuv(trainArgs(dir / "older"));
  CHECK(skipped.exitCode == 2);
  CHECK_THAT(skipped.output, Catch::Contains("--part-skip 0.0, not 6.0"));
  const CommandResult resumed = runTuv(trainArgs(dir / "older") + " --part-skip 0");
  CHECK(resumed.exitCode == 0);
  CHECK_THAT(resumed.output, Catch::Contains("resuming from"));

  // A corrupt checkpoint to resume from: refused naming it, the checkpoints and loss.csv kept.
  fs::copy(dir / "model", dir / "bad_checkpoint", fs::copy_options::recursive);
  fs::remove(dir / "bad_checkpoint" / "generator.safetensors");  // unfinished: resumes from the newest checkpoint
  const fs::path newest = dir / "bad_checkpoint" / "checkpoints" / "step-00000009.safetensors";
  const std::string checkpoint = readFile(newest), losses = readFile(dir / "bad_checkpoint" / "loss.csv");
  writeFileAtomic(newest, checkpoint.substr(0, checkpoint.size() / 3));
  const CommandResult badCheckpoint = runTuv(trainArgs(dir / "bad_checkpoint") + " --quiet");
  CHECK(badCheckpoint.exitCode == 1);
  CHECK(oneLine(badCheckpoint));
  CHECK_THAT(badCheckpoint.output, Catch::Contains("step-00000009.safetensors"));
  CHECK(readFile(newest) == checkpoint.substr(0, checkpoint.size() / 3));
  CHECK(readFile(dir / "bad_checkpoint" / "loss.csv") == losses);
  CHECK(fs::exists(dir / "bad_checkpoint" / "checkpoints" / "step-00000008.safetensors"));
  CHECK_FALSE(fs::exists(dir / "bad_checkpoint" / "generator.safetensors"));

  // A bad numeric flag.
  const CommandResult nanRate = runTuv(trainArgs(dir / "m1") + " --rate nan");
  CHECK(nanRate.exitCode == 2);
  CHECK_THAT(nanRate.output, Catch::Contains("--rate"));
  CHECK_FALSE(fs::exists(dir / "m1"));

  // A batch that cannot fit in the device's memory.
  const CommandResult huge = runTuv("train --run " + smallRun().string() + " --out " + (dir / "m2").string() +
                                    " --preset paper --triplets 4096 --crop 64");
  CHECK(huge.exitCode == 2);
  CHECK(oneLine(huge));
  CHECK_THAT(huge.output, Catch::Contains("--triplets 4096") && Catch::Contains("GB"));
  CHECK_FALSE(fs::exists(dir / "m2"));
}

TEST_CASE("tuv train: networks larger than memory are refused before the model folder", "[train][bad-input]") {
  const fs::path dir = freshDir("train_memory");
  // Networks larger than memory (issue 39, 5): every network with Adam's state counted, refused
  // before the model folder; under TUV_MEMORY_LIMIT and under an address-space limit too, which
  // before ended in the OpenCL driver's abort.
  const std::string smallG = "train --run " + smallRun().string() + " --out " + (dir / "m2").string() +
                             " --channels 8 --blocks 1 --kernel 3 --triplets 2 --crop 16";
  const CommandResult hugeD = runTuv(smallG + " --d-channels 1024 --d-blocks 4 --d-kernel 15");
  CHECK(hugeD.exitCode == 2);
  CHECK(oneLine(hugeD));
  CHECK_THAT(hugeD.output, Catch::Contains("--d-channels 1024") && Catch::Contains("need about 15"));
  const CommandResult limited = runTuv(trainArgs(dir / "m2"), "TUV_MEMORY_LIMIT=300M");
  CHECK(limited.exitCode == 2);
  CHECK(oneLine(limited));
  CHECK_THAT(limited.output, Catch::Contains("need about") && Catch::Contains("allowed by TUV_MEMORY_LIMIT"));
#ifndef __SANITIZE_ADDRESS__  // ASan reserves its shadow memory beyond any such limit
  const CommandResult capped = runTuv(smallG + " --d-channels 384 --d-kernel 7", "prlimit --as=3000000000");
  CHECK(capped.exitCode == 2);
  CHECK(oneLine(capped));
  CHECK_THAT(capped.output, Catch::Contains("address-space limit"));
#endif
  CHECK_FALSE(fs::exists(dir / "m2"));
}

TEST_CASE("tuv infer and tryon: a model or texture changed since refuses, with what changed", "[train][bad-input]") {
  const fs::path dir = freshDir("train_changed");
  REQUIRE(runTuv(trainArgs(dir / "model") + " --quiet").exitCode == 0);
  const std::string iuv = (smallRun() / "synth" / "iuv").string();
  // An option edited in model.json that the weights' shapes do not show (issue 39, 9): it was
  // followed. The generator keeps the model.json it was trained with.
  fs::copy(dir / "model", dir / "edited", fs::copy_options::recursive);
  nlohmann::json edited = nlohmann::json::parse(readFile(dir / "edited" / "model.json"));
  REQUIRE(edited["options"].contains("part_skip"));
  edited["options"]["part_skip"] = 2.5;
  writeFileAtomic(dir / "edited" / "model.json", edited.dump(2));
  const CommandResult skewed =
      runTuv("infer --model " + (dir / "edited").string() + " --iuv " + iuv + " --out " + (dir / "pg6").string());
  CHECK(skewed.exitCode == 1);
  CHECK(oneLine(skewed));
  CHECK_THAT(skewed.output, Catch::Contains("model.json: option part_skip is 2.5, but generator.safetensors was "
                                            "trained with 6"));
  CHECK_FALSE(fs::exists(dir / "pg6"));

  // The same command after its texture or model was replaced at the same path (issue 39, 7): refused,
  // not "already there" with the old frames.
  fs::copy_file(smallRun() / "relocate" / "texture" / "texture.png", dir / "texture.png");
  fs::copy(dir / "model", dir / "swapped", fs::copy_options::recursive);
  const nlohmann::json trained = nlohmann::json::parse(readFile(dir / "model" / "model.json"));
  const std::string mine = "tryon --model " + (dir / "swapped").string() + " --iuv " +
                           (smallRun() / "synth" / "iuv").string() + " --texture " + (dir / "texture.png").string() +
                           " --out " + (dir / "t5.mp4").string();
  REQUIRE(runTuv(mine).exitCode == 0);
  cv::Mat other = cv::imread((dir / "texture.png").string(), cv::IMREAD_UNCHANGED);
  cv::imwrite((dir / "texture.png").string(), cv::Scalar::all(255) - other);
  const CommandResult retextured = runTuv(mine);
  CHECK(retextured.exitCode == 2);
  CHECK_THAT(retextured.output, Catch::Contains("made from --texture as it was then"));
  cv::imwrite((dir / "texture.png").string(), other);
  fs::remove_all(dir / "t5_uv"), fs::remove_all(dir / "t5_frames"), fs::remove(dir / "t5.mp4");
  REQUIRE(runTuv(mine).exitCode == 0);
  nlohmann::json another = trained;  // another model's description
  another["options"].erase("part_skip");
  writeFileAtomic(dir / "swapped" / "model.json", another.dump(2));
  const CommandResult remodelled = runTuv(mine);
  CHECK(remodelled.exitCode == 2);
  CHECK_THAT(remodelled.output, Catch::Contains("made from --model as it was then"));
}

TEST_CASE("tuv infer: a corrupt, foreign or unfinished generator gets one line and no output", "[train][bad-input]") {
  const fs::path dir = freshDir("train_bad_infer");
  REQUIRE(runTuv(trainArgs(dir / "model") + " --quiet").exitCode == 0);
  const std::string generator = readFile(dir / "model" / "generator.safetensors");
  // A corrupt generator, and one of another preset.
  const std::string iuv = (smallRun() / "synth" / "iuv").string();
  fs::copy(dir / "model", dir / "corrupt", fs::copy_options::recursive);
  writeFileAtomic(dir / "corrupt" / "generator.safetensors", generator.substr(0, generator.size() / 2));
  const CommandResult corrupt =
      runTuv("infer --model " + (dir / "corrupt").string() + " --iuv " + iuv + " --out " + (dir / "pg1").string());
  CHECK(corrupt.exitCode == 1);
  CHECK(oneLine(corrupt));
  CHECK_THAT(corrupt.output, Catch::Contains("generator.safetensors"));
  CHECK_FALSE(fs::exists(dir / "pg1"));

  fs::copy(dir / "model", dir / "foreign", fs::copy_options::recursive);
  std::string json = readFile(dir / "foreign" / "model.json");
  json.replace(json.find("\"channels\": 8"), 13, "\"channels\": 16");
  writeFileAtomic(dir / "foreign" / "model.json", json);
  const CommandResult foreign =
      runTuv("infer --model " + (dir / "foreign").string() + " --iuv " + iuv + " --out " + (dir / "pg2").string());
  CHECK(foreign.exitCode == 1);
  CHECK(oneLine(foreign));
  CHECK_THAT(foreign.output, Catch::Contains("generator.safetensors"));
  CHECK_FALSE(fs::exists(dir / "pg2"));

  // An unfinished model.
  fs::copy(dir / "model", dir / "unfinished", fs::copy_options::recursive);
  fs::remove(dir / "unfinished" / "generator.safetensors");
  const CommandResult unfinished =
      runTuv("infer --model " + (dir / "unfinished").string() + " --iuv " + iuv + " --out " + (dir / "pg3").string());
  CHECK(unfinished.exitCode == 1);
  CHECK_THAT(unfinished.output, Catch::Contains("not finished"));

  // A try-on atlas that is no atlas (issue 39, 9: its P^g was made, and left behind, before it was read).
  cv::imwrite((dir / "not_atlas.png").string(), cv::Mat(37, 100, CV_8UC3, cv::Scalar(1, 2, 3)));
  const CommandResult badAtlas = runTuv("tryon --model " + (dir / "model").string() + " --iuv " + iuv + " --texture " +
                                        (dir / "not_atlas.png").string() + " --out " + (dir / "t5.mp4").string());
  CHECK(badAtlas.exitCode == 1);
  CHECK_THAT(badAtlas.output, Catch::Contains("not_atlas.png"));
  CHECK_FALSE(fs::exists(dir / "t5_uv"));
  CHECK_FALSE(fs::exists(dir / "t5.mp4"));

  // Issue 39, 9: --masks bound P^g by the masks of --frames; without them they were ignored.
  const CommandResult masksAlone = runTuv("infer --model " + (dir / "model").string() + " --iuv " + iuv + " --masks " +
                                          iuv + " --out " + (dir / "pg4").string());
  CHECK(masksAlone.exitCode == 2);
  CHECK(oneLine(masksAlone));
  CHECK_THAT(masksAlone.output, Catch::Contains("--masks") && Catch::Contains("--frames"));
  CHECK_FALSE(fs::exists(dir / "pg4"));

  // A model.json that cannot be read as a model: one line naming it, whatever is wrong in it.
  const std::string modelJson = readFile(dir / "model" / "model.json");
  nlohmann::json noTile = nlohmann::json::parse(modelJson), otherFormat = noTile, badChannels = noTile;
  noTile.erase("tile");
  otherFormat["format"] = "something-else";
  badChannels["options"]["channels"] = -3;
  nlohmann::json badMap = nlohmann::json::parse(modelJson), noMap = badMap, newer = badMap, negative = badMap;
  newer["version"] = 99;  // issue 39, 9: both were accepted
  negative["width"] = -96;
  badMap["input_map"] = {{"degree", 9}, {"coefficients", nlohmann::json::array()}};
  noMap["options"]["input_map"] = 2;  // trained with a map it does not hold
  const std::vector<std::pair<std::string, std::string>> broken{
      {modelJson.substr(0, modelJson.size() / 2), "unreadable"},
      {noTile.dump(), "unreadable"},
      {otherFormat.dump(), "not a `tuv train` model"},
      {badChannels.dump(), "channels"},
      {badMap.dump(), "input_map: degree 9"},
      {noMap.dump(), "input_map: degree 0, its options' 2"},
      {newer.dump(), "version 99"},
      {negative.dump(), "width -96"}};
  for (size_t i = 0; i < broken.size(); ++i) {
    const fs::path model = dir / ("broken" + std::to_string(i)), out = dir / ("pg_broken" + std::to_string(i));
    fs::copy(dir / "model", model, fs::copy_options::recursive);
    writeFileAtomic(model / "model.json", broken[i].first);
    const CommandResult r = runTuv("infer --model " + model.string() + " --iuv " + iuv + " --out " + out.string());
    INFO(broken[i].second << ": " << r.output);
    CHECK(r.exitCode != 0);
    CHECK(oneLine(r));
    CHECK_THAT(r.output, Catch::Contains("model.json") && Catch::Contains(broken[i].second));
    CHECK_FALSE(fs::exists(out));
  }
  const CommandResult noModel =
      runTuv("infer --model " + (dir / "absent").string() + " --iuv " + iuv + " --out " + (dir / "pg4").string());
  CHECK(noModel.exitCode == 1);
  CHECK_THAT(noModel.output, Catch::Contains("no such model folder"));
  CHECK_FALSE(fs::exists(dir / "pg4"));
}

}  // namespace tuv::test

namespace tuv::test {

TEST_CASE("tuv run: the train and infer stages, off by default, then keyed like the others", "[train][run]") {
  const fs::path dir = freshDir("train_stages");
  const std::string base = "run --synth --synth-frames 6 --set synth.width=96 --set synth.height=96 --set tile=32";
  const CommandResult plain = runTuv(base + " --out " + (dir / "plain").string() + " 2>&1");
  REQUIRE(plain.exitCode == 0);
  CHECK_FALSE(fs::exists(dir / "plain" / "train"));
  std::string tiny;
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{{"channels", "8"},
                                                                                   {"blocks", "1"},
                                                                                   {"kernel", "3"},
                                                                                   {"d_channels", "8"},
                                                                                   {"d_blocks", "2"},
                                                                                   {"triplets", "2"},
                                                                                   {"crop", "16"},
                                                                                   {"phase1", "3"},
                                                                                   {"phase2", "1"},
                                                                                   {"phase3", "2"}})
    tiny += " --set train." + key + "=" + value;
  const std::string trained = base + " --set train.enabled=true --set infer.enabled=true" + tiny;
  const CommandResult both = runTuv(trained + " --out " + (dir / "both").string() + " 2>&1");
  INFO(both.output);
  REQUIRE(both.exitCode == 0);
  CHECK(fs::exists(dir / "both" / "train" / "generator.safetensors"));
  CHECK(fs::exists(dir / "both" / "infer" / "frame5.npy"));
  CHECK_THAT(readFile(dir / "both" / "eval" / "eval.md"), Catch::Contains("generated"));
  // The stages before train keep their keys; the ones after depend on it.
  auto key = [&](const char* run, const char* stage) {
    return nlohmann::json::parse(readFile(dir / run / stage / "stage.json")).at("key").get<std::string>();
  };
  CHECK(key("both", "relocate") == key("plain", "relocate"));
  CHECK(key("both", "render") != key("plain", "render"));
  // Up to date on a rerun; another train.* value redoes train, infer and what follows.
  const CommandResult again = runTuv(trained + " --out " + (dir / "both").string() + " 2>&1");
  CHECK_THAT(again.output, Catch::Contains("train: up to date") && Catch::Contains("infer: up to date"));
  const CommandResult other = runTuv(trained + " --set train.seed=2 --out " + (dir / "both").string() + " 2>&1");
  CHECK(other.exitCode == 0);
  CHECK_THAT(other.output, Catch::Contains("relocate: up to date"));
  CHECK_THAT(other.output, !Catch::Contains("train: up to date"));
  // Issue 39, 3: a rerun refused on a value found only by its stage (the frames a training may take,
  // G's kernel, the reference frame) leaves the finished run as it was, byte for byte.
  const auto finished = allFiles(dir / "both");
  for (const char* bad : {" --set train.first=100", " --set train.kernel=4", " --set relocate.reference=frame99"}) {
    const CommandResult refused =
        runTuv(trained + " --set train.seed=2" + bad + " --out " + (dir / "both").string() + " 2>&1");
    INFO(bad << ": " << refused.output);
    CHECK(refused.exitCode == 2);
    CHECK(allFiles(dir / "both") == finished);
  }
  const CommandResult noTrain = runTuv(base + " --set infer.enabled=true --out " + (dir / "x").string() + " 2>&1");
  CHECK(noTrain.exitCode == 2);
  CHECK_THAT(noTrain.output, Catch::Contains("infer.enabled needs train.enabled"));
}

}  // namespace tuv::test
