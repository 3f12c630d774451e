#include "host/pipeline/train_job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/io/frame_input.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/io/output_record.hpp"
#include "host/masks/clip_masks.hpp"
#include "host/networks/inference.hpp"
#include "host/networks/training_memory.hpp"
#include "host/pipeline/model_folder.hpp"
#include "host/pipeline/run_config.hpp"
#include "host/pipeline/training_log.hpp"
#include "host/runtime/memory_budget.hpp"
#include "host/texture/texture.hpp"
#include "host/viz/colours.hpp"
#include "host/viz/panels.hpp"
#include "host/warp/warp.hpp"

namespace tuv {

void TrainJob::declare(ParamTable& t) {
  options.declare(t);
  t.add("first", first, "the first frame trained on (index)", Range::atLeast(0));
  t.add("count", count, "frames trained on from --first (0 = to the end)", Range::atLeast(0));
}

void TrainJob::declareOutputs(ParamTable& t) {
  t.add("checkpoint_every", checkpointEvery, "write a checkpoint every N steps (and at the end)",
        Range::between(1, 10000000));
  t.add("sample_every", sampleEvery, "write sample renders every N steps (and at the end)",
        Range::between(1, 10000000));
  t.add("log_every", logEvery, "a loss row (loss.csv) and a progress line every N steps", Range::between(1, 10000000));
}

// ----------------------------------------------------------------- the model folder
namespace {
// What the model learns from: the files, the frames' size, T_o.
struct TrainingInputs {
  FrameSequence frames;
  std::vector<size_t> selected;
  std::vector<fs::path> raw, target;
  MaskOptions masks;
  fs::path texture;
  int width = 0, height = 0, tile = 0;
  UvInputMap inputMap;  // fitted on raw, target (TrainOptions::inputMap)
};

TrainingInputs findInputs(const TrainJob& job, const TrainOptions& options) {
  RunInput in{job.frames, job.iuv, job.masks};
  if (job.frames.empty() != job.iuv.empty()) throw UsageError("train: give both --frames and --iuv, or neither");
  if (job.frames.empty()) in = readRunInput(job.run);
  const fs::path relocated = job.run / "relocate";
  if (!fs::is_directory(relocated))
    throw InputError(relocated.string(), "missing: the run has no relocation (P^f) yet; finish `tuv run` first");
  TrainingInputs t{FrameSequence::open(in.frames), {}, {}, {}, {}, {}, 0, 0, 0, {}};
  t.masks = withClipMasks(in.masks, t.frames, in.iuv, job.quiet);
  const int n = static_cast<int>(t.frames.size());
  const int end = job.count == 0 ? n : job.first + job.count;
  if (job.first >= n || end > n)
    throw UsageError("--first " + std::to_string(job.first) + " --count " + std::to_string(job.count) +
                     ": the run has " + std::to_string(n) + " frames");
  if (end - job.first < 3) throw UsageError("train: at least 3 frames (one triplet)");
  for (int i = job.first; i < end; ++i) t.selected.push_back(i);
  const std::vector<fs::path> raw = pairIuvFiles(t.frames.names(), in.iuv, t.selected);
  for (size_t i : t.selected) {
    t.raw.push_back(raw[i]);
    const fs::path target = relocated / (t.frames.name(i) + ".npy");
    if (!fs::exists(target))
      throw InputError(target.string(), "missing: the relocation is not finished; finish `tuv run` first");
    t.target.push_back(target);
  }
  const UvMap first = readIuv(t.raw.front());
  t.width = first.width();
  t.height = first.height();
  // T_o: for the image terms (v3), and for the sample pictures whenever the run has it.
  t.texture = relocated / "texture" / "texture.png";
  if (!fs::exists(t.texture)) {
    if (options.usesImages())
      throw InputError(t.texture.string(), "missing: T_o is written when the relocation finishes");
    t.texture.clear();
  }
  return t;
}

nlohmann::json modelJson(const TrainOptions& options, const TrainingInputs& in) {
  nlohmann::json names = nlohmann::json::array();
  for (size_t i : in.selected) names.push_back(in.frames.name(i));
  nlohmann::json j{{"format", kModelFormat}, {"version", kModelVersion}, {"options", valuesOf(options)},
                   {"frames", names},        {"width", in.width},        {"height", in.height},
                   {"tile", in.tile}};
  if (!in.inputMap.identity()) j["input_map"] = in.inputMap.toJson();
  return j;
}

// The map G's input goes through: a model folder's own when it has one of the degree asked for
// (a resumed run goes on with the map its checkpoints learnt with, whatever build fits it now),
// else fitted on the training frames.
// `existing`: the folder's model.json (null when there is none).
UvInputMap inputMapOf(const nlohmann::json& existing, const fs::path& file, const TrainOptions& options,
                      const TrainingInputs& in) {
  if (options.inputMap > 0 && existing.contains("input_map")) {
    const UvInputMap stored = UvInputMap::fromJson(existing["input_map"], file.string());
    if (stored.degree == options.inputMap) return stored;
  }
  return UvInputMap::fit(in.raw, in.target, options.inputMap);
}

// The frames (B, G, R, 8-bit) black outside their masks, as the official's matted frames.
std::vector<cv::Mat> maskedFrames(const TrainingInputs& in) {
  std::vector<cv::Mat> out;
  for (size_t k = 0; k < in.selected.size(); ++k) {
    const FrameInput f = loadFrameInput(in.frames, in.selected[k], in.raw[k], in.masks);
    cv::Mat bgr = toBgr8(f.image), black(bgr.size(), bgr.type(), cv::Scalar::all(0));
    bgr.copyTo(black, f.mask);
    out.push_back(black);
  }
  return out;
}

// One row per sample frame: the frame | T_o through P^f | T_o through P^g | P^g's IUV.
void writeSamples(const fs::path& file, TensorPool& pool, Generator& g, const TrainingInputs& in,
                  const TrainOptions& options, const cv::Mat& texture) {
  std::vector<cv::Mat> rows;
  const AtlasLayout atlas = AtlasLayout::densePose(in.tile);
  for (size_t k : contactFrames(in.selected.size(), 3)) {
    const UvMap target = readIuv(in.target[k]);
    InferenceOptions inference;
    inference.every = options.every;
    inference.inputMap = in.inputMap;
    const UvMap generated =
        generateIuv(pool, g, withNeighbours(readIuv(in.raw[k]), in.raw, k, options.context), inference);
    Panels panels{{in.frames.read(in.selected[k]), in.frames.name(in.selected[k])}};
    if (!texture.empty()) {
      panels.emplace_back(toBgr8(gatherReference(target, texture, atlas, Sampling::Bilinear)), "T_o via P^f");
      panels.emplace_back(toBgr8(gatherReference(generated, texture, atlas, Sampling::Bilinear)), "T_o via P^g");
    }
    panels.emplace_back(iuvColours(generated), "P^g");
    for (auto& [image, label] : panels)
      if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
    rows.push_back(panelRow(panels));
  }
  cv::Mat sheet;
  cv::vconcat(rows, sheet);
  writeImageAtomic(file, sheet);
}

void validateTrainJob(const TrainJob& job) {
  TrainJob copy = job;  // the table binds to what it declares
  ParamTable t;
  copy.declare(t);
  copy.declareOutputs(t);
  t.validate();
  if (job.out.empty()) throw UsageError("train: no model folder: give --out");
}

// T_o (CV_32FC4) for the image terms; its tile into `in`.
cv::Mat readAtlas(TrainingInputs& in) {
  cv::Mat atlas = readTexture(in.texture);
  if (atlas.cols % 4 != 0 || atlas.rows * 4 != atlas.cols * 6)
    throw InputError(in.texture.string(), "is not a DensePose atlas (4N x 6N texels)");
  in.tile = atlas.cols / 4;
  return atlas;
}

// The frames' size at TrainOptions::every, as G trains on them.
cv::Size trainedSize(const TrainingInputs& in, const TrainOptions& options) {
  return {(in.width + options.every - 1) / options.every, (in.height + options.every - 1) / options.every};
}

// Refuses networks and a batch that cannot fit: each replica's parameters, Adam's state,
// activations, columns and frames (replicaMemory) on its device, all replicas on the host.
// Returns what all replicas hold together.
uint64_t checkMemory(const TrainOptions& options, const TrainingInputs& in, const std::vector<Device*>& devices) {
  const cv::Size trained = trainedSize(in, options);
  const int64_t framePixels = int64_t(in.selected.size()) * trained.area();
  const ReplicaMemory one =
      replicaMemory(options, (options.triplets + options.shards - 1) / options.shards, framePixels);
  const int onEach = (options.shards + int(devices.size()) - 1) / int(devices.size());
  std::vector<DeviceInfo> used;
  for (size_t d = 0; d < std::min<size_t>(devices.size(), options.shards); ++d) used.push_back(devices[d]->info());
  MemoryNeed need;
  need.job = "train";
  need.cause = "G (" + std::to_string(options.generatorShape().parameterCount()) +
               " parameters), the discriminators (--d-channels " + std::to_string(options.discriminatorChannels) +
               ", --d-blocks " + std::to_string(options.discriminatorBlocks) + ", --d-kernel " +
               std::to_string(options.discriminatorKernel) + ") with Adam's state, and --triplets " +
               std::to_string(options.triplets) + " of --crop " + std::to_string(options.crop) +
               (onEach > 1 ? " per replica" : "");
  // Each device holds its replicas; the host the process once, and each replica whole where the
  // device is the host's CPU, else the frames and a copy of the weights.
  need.perWorker = one.total() * uint64_t(onEach);
  need.largestBuffer = one.largestBuffer;
  requireMemory(need, used, 0, UINT64_MAX, "");
  uint64_t host = trainingProcessBytes();
  for (int r = 0; r < options.shards; ++r)
    host += devices[r % devices.size()]->info().type == "cpu" ? one.total() : one.hostCopy;
  need.perWorker = host;
  requireMemory(need, {}, 1);
  return host;
}

// The training loop's outputs around each step: loss rows and progress, samples, checkpoints.
class TrainingOutputs {
 public:
  TrainingOutputs(const TrainJob& job, const TrainingInputs& in, const TrainOptions& options, const cv::Mat& atlas,
                  const nlohmann::json& model)
      : job_(job), in_(in), options_(options), atlas_(atlas), model_(model.dump()) {}

  // The newest checkpoint into `trainer`, and loss.csv cut back to it; the step resumed from.
  int resume(Trainer& trainer) {
    const std::vector<int> saved = checkpointSteps(job_.out);
    int logged = 0;  // the loss rows written up to the checkpoint (older ones: a row every --log-every)
    if (!saved.empty()) {
      const fs::path file = checkpointPath(job_.out, saved.back());
      const Checkpoint c = readCheckpoint(file);
      trainer.load(c, file);
      const auto rows = c.metadata.find("loss_rows");
      logged = rows != c.metadata.end() ? std::atoi(rows->second.c_str()) : trainer.steps() / job_.logEvery;
      if (!job_.quiet)
        std::fprintf(stderr, "train: resuming from %s (step %d)\n", file.string().c_str(), trainer.steps());
    }
    const int rows = startLossCsv(job_.out / "loss.csv", trainer.steps());
    rows_ = rows;
    if (rows < logged)  // deleted, cut or garbled since: those losses are gone, and say so
      std::fprintf(stderr,
                   "train: warning: %s held %d of the %d loss rows up to step %d (deleted, cut or damaged since): "
                   "the curve has a gap there\n",
                   (job_.out / "loss.csv").string().c_str(), rows, logged, trainer.steps());
    return trainer.steps();
  }

  void afterStep(Trainer& trainer, Progress& progress, std::vector<double>& losses) {
    const int s = trainer.steps(), total = options_.totalSteps();
    if (s % job_.logEvery == 0 || s == total) {
      losses = trainer.losses();
      std::ofstream(job_.out / "loss.csv", std::ios::app) << csvRow(s, trainer.phase(), losses);
      ++rows_;
      progress.show(s, trainer.phase(), losses);
    }
    if (s % job_.sampleEvery == 0 || s == total) {
      char name[48];
      std::snprintf(name, sizeof name, "step-%08d.png", s);
      writeSamples(job_.out / "samples" / name, trainer.pool(), trainer.generator(), in_, options_, atlas_);
    }
    if (s % job_.checkpointEvery == 0 || s == total) {
      Checkpoint c;
      trainer.save(c);
      c.metadata["model"] = model_;
      c.metadata["loss_rows"] = std::to_string(rows_);  // what a resume from it should find in loss.csv
      writeCheckpoint(checkpointPath(job_.out, s), c);
      pruneCheckpoints(job_.out);
      plotLosses(job_.out);
    }
  }

  void writeGenerator(Generator& g, const fs::path& file) {
    Checkpoint c;
    saveWeights(g, c);
    c.metadata["model"] = model_;
    writeCheckpoint(file, c);
  }

 private:
  const TrainJob& job_;
  const TrainingInputs& in_;
  const TrainOptions& options_;
  const cv::Mat& atlas_;
  std::string model_;
  int rows_ = 0;  // loss.csv's rows, for the checkpoints' metadata
};

// The run's first lines: what is trained, on which frames, for how many steps, where to; and
// how each batch is spread when there is more than one device or shard.
void printPlan(const TrainJob& job, const TrainOptions& o, const TrainingInputs& in, const nlohmann::json& model,
               size_t devices, uint64_t memory) {
  if (job.quiet) return;
  const std::string variant = model["options"]["variant"];
  const std::string phases = o.usesImages() ? " (" + std::to_string(o.phase1) + " + " + std::to_string(o.phase2) +
                                                  " + " + std::to_string(o.phase3) + ")"
                                            : " (phase 1 alone)";
  std::fprintf(stderr,
               "train: %s, %s preset: G %d channels x %d blocks, %dx%d kernels; %d triplets of %dx%d crops; %zu "
               "frames of %s; %d steps%s -> %s\n",
               variant.c_str(), o.preset.c_str(), o.channels, o.blocks, o.kernel, o.kernel, o.triplets, o.crop, o.crop,
               in.selected.size(), job.run.string().c_str(), o.totalSteps(), phases.c_str(), job.out.string().c_str());
  std::fprintf(stderr, "train: about %.2f GB of memory for the networks, Adam's state, a batch and the frames\n",
               double(memory) / 1e9);
  if (devices > 1 || o.shards > 1)
    std::fprintf(stderr, "train: %d shard(s) of each batch on %zu device(s)%s\n", o.shards,
                 std::min(devices, size_t(o.shards)),
                 o.shards == 1 && devices > 1 ? " (--shards N spreads a batch over N)" : "");
}

void checkCrop(const TrainingInputs& in, const TrainOptions& options) {
  const cv::Size trained = trainedSize(in, options);
  if (options.crop > std::min(trained.width, trained.height))
    throw UsageError("--crop " + std::to_string(options.crop) + " is larger than the frames trained on (" +
                     std::to_string(trained.width) + "x" + std::to_string(trained.height) + " at --every " +
                     std::to_string(options.every) + ")");
}

// What the trainer learns from: v3 adds the frames, masked, and T_o.
TrainingData trainingDataOf(const TrainingInputs& in, const TrainOptions& options, const cv::Mat& atlas) {
  TrainingData data{in.raw, in.target, in.inputMap, {}, {}, atlas};
  if (options.usesImages()) {
    data.frames = maskedFrames(in);
    for (size_t i : in.selected) data.frameNames.push_back(in.frames.source(i));
  }
  return data;
}
}  // namespace

TrainReport runTrainJob(const TrainJob& job) {
  validateTrainJob(job);
  const TrainOptions options = job.options.resolved();
  checkDeviceSpec(job.devices);
  TrainingInputs in = findInputs(job, options);
  const fs::path modelFile = job.out / "model.json";
  const nlohmann::json existing = fs::exists(modelFile) ? readModelJson(modelFile) : nlohmann::json();
  in.inputMap = inputMapOf(existing, modelFile, options, in);
  const cv::Mat atlasImage = in.texture.empty() ? cv::Mat() : readAtlas(in);
  checkCrop(in, options);  // before the model folder is made (a model.json left behind would block the next train)
  const nlohmann::json model = modelJson(options, in);
  claimModelFolder(job.out, existing, model);

  TrainReport report;
  report.generator = job.out / "generator.safetensors";
  report.steps = options.totalSteps();
  if (fs::exists(report.generator) && fs::exists(job.out / "model.json")) {
    report.alreadyDone = true;
    if (!job.quiet)
      std::fprintf(stderr, "train: %s is trained (%d steps): nothing to do\n", job.out.string().c_str(), report.steps);
    return report;
  }

  // One writer at a time: two would each append every loss row.
  FileLock writing = fs::is_directory(job.out) ? soleWriter(job.out, "train") : FileLock();
  const auto opened = openDevices(effectiveDeviceSpec(job.devices));
  std::vector<Device*> devices;
  for (const auto& d : opened) devices.push_back(d.get());
  const uint64_t memory = checkMemory(options, in, devices);
  printPlan(job, options, in, model, devices.size(), memory);
  Trainer trainer(devices, options, trainingDataOf(in, options, atlasImage));

  makeOutputFolder(job.out);
  if (!writing.held()) {  // a folder made since: another train may have begun it meanwhile
    writing = soleWriter(job.out, "train");
    if (fs::exists(modelFile)) claimModelFolder(job.out, readModelJson(modelFile), model);
  }
  makeOutputFolder(job.out / "checkpoints");
  makeOutputFolder(job.out / "samples");
  writeFileAtomic(job.out / "model.json", model.dump(2) + "\n");
  TrainingOutputs outputs(job, in, options, atlasImage, model);
  report.resumedFrom = outputs.resume(trainer);
  Progress progress(job.quiet, report.steps, trainer.steps());
  // Test hook: TUV_TEST_STEP_DELAY_MS slows every step, so that a test can kill a run half-way.
  const char* delay = std::getenv("TUV_TEST_STEP_DELAY_MS");
  while (trainer.steps() < report.steps) {
    if (delay && *delay) std::this_thread::sleep_for(std::chrono::milliseconds(std::atoi(delay)));
    trainer.step();
    outputs.afterStep(trainer, progress, report.losses);
  }
  progress.finish();
  outputs.writeGenerator(trainer.generator(), report.generator);  // last: its presence marks the model done
  report.seconds = progress.seconds();
  report.stepsPerSecond = (report.steps - report.resumedFrom) / std::max(report.seconds, 1e-9);
  return report;
}

}  // namespace tuv
