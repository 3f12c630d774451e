// `tuv train` through the command line (host/pipeline/train_job.hpp) on a small `tuv run
// --synth`: kill -9 then the same command gives the files of a run never stopped; another command
// into the same model folder, a run without relocation, a model.json that is not a model's and a
// bad flag are refused in one line with nothing overwritten; the train and infer stages of tuv run.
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
#include "tests/pipeline/train_fixture.hpp"

namespace tuv::test {

namespace {
// A loss.csv damaged before a resume of the finished model `dir`/killed (the same as
// `dir`/straight): rows doubled (as two writers made them) and garbage are left out, and rows
// lost are said, not lost silently.
void checkDamagedLossCsv(const fs::path& dir) {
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

  checkDamagedLossCsv(dir);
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
  checkSameFrames(dir / "pg", dir / "pg_one_chart");
}

namespace {
// A resumed run goes on with the folder's own map, not a new fit (another build may fit other last
// bits): a map edited in model.json resumes, and stays. `model`: dir/model's model.json.
void checkResumeKeepsItsMap(const fs::path& dir, const nlohmann::json& model) {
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
}
}  // namespace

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
  checkResumeKeepsItsMap(dir, model);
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
  checkSameFrames(dir / "pg", dir / "pg_unmapped");
}

TEST_CASE("tuv train: bad input gets one line and nothing is written", "[train][bad-input]") {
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

TEST_CASE("tuv train: a model folder of another command or with a corrupt checkpoint is refused and kept",
          "[train][bad-input]") {
  const fs::path dir = freshDir("train_bad_model");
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