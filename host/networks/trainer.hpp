#pragma once
// TemporalUV's training schedule: the three phases one after another, as the
// official three scripts run them, over one TrainingSet.
//   phase 1  G, D_s, D_t (PhaseOne; Adam at `rate`)
//   phase 2  D_img alone, G frozen (PhaseTwo; Adam at `rate`)
//   phase 3  everything, at `phase3_rate` (PhaseThree; fresh Adams, as the official restores
//            only the weights)
// V1 and V2 train phase 1 alone (their losses have no image terms); V3 all three.
// Step s (from 1) draws its batch from a seed that depends on (seed, s) alone, and every kernel
// gives the same bits every run, so a run resumed from a checkpoint continues exactly as one
// never stopped (Trainer::save / load).
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "host/core/params.hpp"
#include "host/networks/input_map.hpp"
#include "host/networks/loss_terms.hpp"
#include "host/networks/phase_three.hpp"
#include "host/networks/training_set.hpp"
#include "host/nn/data_parallel.hpp"

namespace tuv {

// Every constant of training. The ones that are 0 by default come from the preset:
//            channels blocks kernel d_channels triplets phase1 phase2 phase3  rate phase3_rate floor decay_from
//   paper       128     30     7       128        32    50000  50000 100000  1e-5     1e-6     100      1
//   cpu          32      6     5        32         8     1800    150    350  2e-4     2e-5       1      1
// (blocks with --input uv, the SMPL-style input: paper 20, as the paper's; cpu 6)
// (why the cpu preset's rates are the paper's x20, its image-gradient floor 1 and its rate
// constant: docs/RESULTS.md, "The cpu preset's rates and image-gradient floor" and "What the cpu
// preset learns")
// What G's U, V residual is added to (--uv-base); resolved() turns Auto into one of the others.
enum class UvBase { Auto, Frame, Mean };

struct TrainOptions {
  std::string preset = "cpu";  // cpu | paper
  Variant variant = Variant::V3;
  int channels = 0, blocks = 0, kernel = 0;  // G
  double slope = GeneratorShape().slope;     // G's LeakyReLU, the official's
  int discriminatorChannels = 0;
  int discriminatorBlocks = 4;                            // 32 x 32 crops -> 2 x 2 logits, as the official
  int discriminatorKernel = DiscriminatorShape().kernel;  // the official 4
  TransformRanges transforms;                             // the random f of D_t's real triplets
  int triplets = 0;                                       // per batch
  int crop = 32;
  int every = 1;                 // train (and infer) at every k-th pixel; the official: 4 on 940 x 720 frames
  double cropPerson = 0.3;       // TrainingSet::drawOnPerson (0: the official's uniform windows; models before it: 0)
  bool identityStart = true;     // Generator::zeroUvResidual at the start (the official: Xavier)
  double partSkip = 6;           // GeneratorShape::partSkip (0: the official; models before it: 0)
  bool partsIn = true;           // GeneratorShape::partsIn: --input iuv (true) or uv (SMPL-style)
  int context = 2;               // GeneratorShape::context (0: one frame, the official; models before it: 0)
  UvBase uvBase = UvBase::Auto;  // GeneratorShape::meanBase (models before it: frame)
  int inputMap = 0;              // UvInputMap's degree (0: none, the official)
  bool foregroundUvLoss = true;  // U, V L2 on the target's body parts only (the official: every pixel)
  int phase1 = 0, phase2 = 0, phase3 = 0;  // steps of each phase
  AdamOptions adam;                        // phases 1 and 2 (its rate: `rate`)
  double rate = 0, phase3Rate = 0;
  double decayFrom = 0;  // phase 1's rate falls from here (a fraction of phase 1) to phase3Rate; 1 = constant
  double imageGradientFloor = 0;
  LossWeights weights;
  int shards = 1;  // replicas a batch is cut among, spread over the devices (Trainer)
  uint64_t seed = 1;

  void declare(ParamTable& table);
  // A copy with the preset's values where this has 0 (no part skip without parts in the input,
  // --uv-base auto made frame or mean); UsageError for an unknown preset.
  TrainOptions resolved() const;
  GeneratorShape generatorShape() const;  // of a resolved() copy
  DiscriminatorShape discriminatorShape(int inputChannels) const;
  int totalSteps() const;  // V1, V2: phase 1's
  // The phase of step `step` (1, 2 or 3) and its step within the phase (from 1).
  std::pair<int, int> phaseOf(int step) const;
  bool usesImages() const { return variant == Variant::V3; }
  // The loss weights at step `inPhase` of `phase` (1 or 3): the official schedule, weighted.
  LossSchedule scheduleAt(int phase, int inPhase) const;
  // Adam's rate at step `inPhase` of `phase`: `rate`, falling geometrically over phase 1's steps
  // after decayFrom to phase3Rate at its end (then phase 3's); phase 2's D_img at `rate`.
  double rateAt(int phase, int inPhase) const;

 private:
  void declareNetworks(ParamTable& table);  // declare()'s, in --help's order
  void declareInput(ParamTable& table);
  void declareSteps(ParamTable& table);
};

// What a trainer learns from, on the host; each replica loads it onto its device.
struct TrainingData {
  std::vector<fs::path> raw, target;  // each frame's raw IUV (the input) and P^f (the target)
  UvInputMap inputMap;                // the raw U, V through it (TrainOptions::inputMap)
  std::vector<cv::Mat> frames;        // v3: 8-bit B, G, R, black outside the person
  std::vector<std::string> frameNames;
  cv::Mat atlas;  // v3: T_o (CV_32FC4, alpha ignored), a DensePose atlas
};

// The phases on `shards` replicas (TrainOptions::shards): replica r on devices[r mod D], each
// with its own copy of the networks and the data, each step's batch cut into shards of whole
// triplets (DataParallel). Each of a step's sync points (the official's session calls) is one
// DataParallel::step: the batch gradient on replica 0, Adam there, its weights to the others.
// The bits depend on the number of shards, not of devices. One shard: nothing leaves the device.
class Trainer {
 public:
  Trainer(const std::vector<Device*>& devices, const TrainOptions& options, const TrainingData& data);
  ~Trainer();

  void step();  // step steps() + 1
  int steps() const { return steps_; }
  int phase() const { return phase_; }
  // The last step's losses by column (lossColumns() order), the replicas' weighted by their
  // shares; NaN for a term of another phase.
  std::vector<double> losses();

  // Every network's weights ("g.", "ds.", "dt.", "dimg.") and the Adam state of the phase in
  // progress ("adam.*"), with the step in the metadata. load() refuses a checkpoint of another
  // shape (InputError naming `file`: "another preset?") and changes nothing then.
  void save(Checkpoint& checkpoint);
  void load(const Checkpoint& checkpoint, const fs::path& file);

  Generator& generator();  // replica 0's
  TensorPool& pool();      // replica 0's

 private:
  struct Replica;
  static std::vector<std::pair<std::string, Adam*>> optimizers(Replica& r);  // of its phase in progress
  void enterPhase(int phase);  // every replica's phase objects, with fresh Adams
  // The sync point (DataParallel::step): `compute` on every replica, the batch gradient of
  // `models` into replica 0's, `apply` there, and the models' weights to the other replicas.
  using ModelsOf = std::function<std::vector<Model*>(Replica&)>;
  void together(const std::function<void(Replica&)>& compute, const ModelsOf& models,
                const std::function<void(Replica&)>& apply);

  TrainOptions options_;
  DataParallel parallel_;  // replica r runs shard r
  std::vector<std::unique_ptr<Replica>> replicas_;
  int steps_ = 0, phase_ = 0;
};

}  // namespace tuv
