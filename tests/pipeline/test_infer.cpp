// `tuv infer` and `tuv tryon` through the command line (host/pipeline/infer_job.hpp) on a model
// of a small `tuv run --synth`: inference on IUVs of another size than training only changes the
// tiling, its shards together write what one run writes, the temporal mean; a corrupt or foreign
// generator, or a model or texture changed since, is refused in one line with no output.
#include <catch2/catch.hpp>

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

namespace {
// tuv tryon with the model `dir`/model, whose P^g of the small run is in `dir`/pg (and bounded by
// the frames' masks in `dir`/pg_masked): P^g of the poses, then the atlas through it, head and
// hands from the frames.
void checkTryOn(const fs::path& dir) {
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

  checkTryOn(dir);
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
  checkSameFrames(dir / "sharded", dir / "whole");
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

namespace {
// A model.json that cannot be read as a model (copies of `dir`/model edited): one line naming it,
// whatever is wrong in it, and no output.
void checkBrokenModelJsons(const fs::path& dir, const std::string& iuv) {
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
}
}  // namespace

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

  checkBrokenModelJsons(dir, iuv);
  const CommandResult noModel =
      runTuv("infer --model " + (dir / "absent").string() + " --iuv " + iuv + " --out " + (dir / "pg4").string());
  CHECK(noModel.exitCode == 1);
  CHECK_THAT(noModel.output, Catch::Contains("no such model folder"));
  CHECK_FALSE(fs::exists(dir / "pg4"));
}

}  // namespace tuv::test
