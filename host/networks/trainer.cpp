#include "host/networks/trainer.hpp"

#include <cmath>
#include <map>

#include "host/core/errors.hpp"
#include "host/nn/init.hpp"

namespace tuv {

namespace {
struct Preset {
  int channels, blocks, uvBlocks, kernel, discriminatorChannels, triplets, phase1, phase2, phase3;
  double rate, phase3Rate, imageGradientFloor, decayFrom;
};
const std::map<std::string, Preset>& presets() {
  // cpu: 20 to 75 minutes on 2 cores, by the day (docs/RESULTS.md, "Training the generator", "Speed"); paper: the
  // paper's networks and steps.
  static const std::map<std::string, Preset> p{
      {"paper", {128, 30, 20, 7, 128, 32, 50000, 50000, 100000, 1e-5, 1e-6, 100, 1}},
      {"cpu", {32, 6, 6, 5, 32, 8, 1800, 150, 350, 2e-4, 2e-5, 1, 1}}};
  return p;
}
const std::string kFromPreset = " (0 = the preset's)";  // the help of a flag whose 0 is the preset's

template <class T>
void orPreset(T& value, T preset) {
  if (value == 0) value = preset;
}
}  // namespace

LossSchedule TrainOptions::scheduleAt(int phase, int inPhase) const {
  return LossSchedule::at(phase, inPhase, weights);
}

void TrainOptions::declare(ParamTable& t) {
  declareNetworks(t);
  declareInput(t);
  declareSteps(t);
}

// The networks' shapes and D_t's random f.
void TrainOptions::declareNetworks(ParamTable& t) {
  t.add("preset", preset, "network sizes and steps: cpu (2 cores, minutes) or paper (the paper's)", {"cpu", "paper"});
  t.addChoice("variant", variant,
              "the paper's ablations: v1 = L2 + D_s; v2 = v1 + smoothness + D_t; v3 = all, image terms",
              {{"v3", Variant::V3}, {"v2", Variant::V2}, {"v1", Variant::V1}});
  t.add("channels", channels, "G's channels" + kFromPreset, Range::between(0, 1024));
  t.add("blocks", blocks, "G's residual blocks" + kFromPreset, Range::between(0, 200));
  t.add("kernel", kernel, "G's kernel size, odd" + kFromPreset, Range::between(0, 15));
  // keyedOnlyWhenChanged: added after run folders trained with the train stage, which keep their keys.
  t.add("slope", slope, "G's LeakyReLU slope (the official 0.2)", Range::between(0, 1))
      .keyedOnlyWhenChanged(GeneratorShape().slope);
  t.add("d_channels", discriminatorChannels, "the discriminators' channels" + kFromPreset, Range::between(0, 1024));
  t.add("d_blocks", discriminatorBlocks, "the discriminators' stride-2 blocks", Range::between(1, 8));
  t.add("d_kernel", discriminatorKernel, "the discriminators' kernel size (the official 4)", Range::between(2, 15))
      .keyedOnlyWhenChanged(DiscriminatorShape().kernel);  // as --slope
  const TransformRanges official;
  t.add("f_shift", transforms.shift,
        "D_t's real triplets, the random f: its shifts, -N..N pixels in rows and columns (the official 3; 0: no "
        "shifts)",
        Range::between(0, 64))
      .keyedOnlyWhenChanged(official.shift);
  t.add("f_scale", transforms.scale,
        "the random f: its scales, 1 - S .. 1 + S in steps of 0.001 (the official 0.1; 0: no scaling)",
        Range::between(0, 0.5))
      .keyedOnlyWhenChanged(official.scale);
  t.add("f_degrees", transforms.degrees,
        "the random f: its rotations, -N..N-1 whole degrees (the official 2; 0: no rotations)", Range::between(0, 45))
      .keyedOnlyWhenChanged(official.degrees);
}

// G's input and the batches: what a step learns from.
void TrainOptions::declareInput(ParamTable& t) {
  t.add("triplets", triplets, "triplets per batch" + kFromPreset, Range::between(0, 4096));
  t.add("crop", crop, "crop size in pixels (after --every)", Range::between(8, 1024));
  t.add("crop_person", cropPerson,
        "each triplet's crop is drawn again (up to 32 times) until the target's person fills at least this share of "
        "it in the triplet's first frame (0 = the official's uniform crops, most of them background where the "
        "person fills a quarter of the frame)",
        Range::between(0, 1))
      .keyedOnlyWhenChanged(0);
  t.add("every", every, "train and infer at every k-th pixel (the official: 4 on 940x720 frames)",
        Range::between(1, 16));
  t.add("identity_start", identityStart,
        "G starts as the identity on U, V: its output convolution's U, V weights at zero, so training starts from "
        "the raw UVs (the official: Xavier like every layer, which adds noise to them)");
  t.addChoice("input", partsIn,
              "G's input: iuv (the raw one-hot parts and U, V, DensePose's) or uv (U, V alone: the paper's SMPL-style "
              "input, for UVs of one chart; G still learns the target's parts; no part skip; the paper preset's G "
              "has 20 blocks then)",
              std::vector<std::pair<std::string, bool>>{{"iuv", true}, {"uv", false}})
      .keyedOnlyWhenChanged("iuv");  // as --slope
  t.add("context", context,
        "G's input holds the raw IUV of frames t-K..t+K, its output frame t's (0 = frame t alone, the official): "
        "the neighbours tell DensePose's jitter from the person's motion; the first and last frames are repeated "
        "past the ends, in training and in tuv infer",
        Range::between(0, 4))
      .keyedOnlyWhenChanged(0);
  t.addChoice("uv_base", uvBase,
              "what G's U, V residual is added to: frame (frame t's raw U, V), mean (with --context, each pixel's "
              "raw U, V averaged over the frames t-K..t+K whose part there is frame t's: G starts as the trivial "
              "baseline of tuv smooth and learns what it misses) or auto (mean with --context 1 or more and --input "
              "iuv, else frame)",
              std::vector<std::pair<std::string, UvBase>>{
                  {"auto", UvBase::Auto}, {"frame", UvBase::Frame}, {"mean", UvBase::Mean}})
      .keyedOnlyWhenChanged("frame");
  t.add("input_map", inputMap,
        "G sees the raw U, V through a polynomial of this degree per body part, fitted by least squares to the "
        "target's on the training frames (0 = off, the official): DensePose's U, V and P^f's differ by a smooth "
        "warp of each part; the map starts G nearer its target",
        Range::between(0, UvInputMap::kMaxDegree))
      .keyedOnlyWhenChanged(0);
  t.add("part_skip", partSkip,
        "added to G's logit of each pixel's raw part, so that G starts by copying the raw part map and learns "
        "where to change it, as it starts from the raw U, V (0 = off, the official; 6 gives the raw part 94 % of "
        "the probability among 25 equal logits)",
        Range::between(0, 100));
  t.add("foreground_uv_loss", foregroundUvLoss,
        "the U, V L2 counts only pixels whose target is a body part (the official: every pixel; G's U, V on "
        "background are never used, infer writes 0 there, and matching them there made G learn to erase the raw "
        "IUV's spill instead of the person's UVs)");
}

// The steps, the rates and the loss weights.
void TrainOptions::declareSteps(ParamTable& t) {
  t.add("phase1", phase1, "steps of phase 1 (G, D_s, D_t)" + kFromPreset, Range::between(0, 10000000));
  t.add("phase2", phase2, "steps of phase 2 (D_img alone; v3)" + kFromPreset, Range::between(0, 10000000));
  t.add("phase3", phase3, "steps of phase 3 (everything; v3)" + kFromPreset, Range::between(0, 10000000));
  t.add("rate", rate, "Adam's learning rate in phases 1 and 2" + kFromPreset, Range::between(0, 1));
  adam.declare(t, false);
  t.add("phase3_rate", phase3Rate, "Adam's learning rate in phase 3" + kFromPreset, Range::between(0, 1));
  t.add("decay_from", decayFrom,
        "phase 1's rate falls geometrically from --rate, after this fraction of phase 1, to --phase3-rate at its "
        "end (1 = constant, the official)" +
            kFromPreset,
        Range::between(0, 1));
  t.add("image_gradient_floor", imageGradientFloor,
        "phase 3: G's image-term gradients under this in magnitude are zeroed (paper: the official 100)" + kFromPreset,
        Range::between(0, 1e9));
  weights.declare(t);
  t.add("shards", shards,
        "cut each batch among N replicas spread over the devices (--devices); the result depends on N, not "
        "on the devices",
        Range::between(1, 1024));
  t.add("seed", seed, "seed of the weights and of every batch");
}

TrainOptions TrainOptions::resolved() const {
  const auto found = presets().find(preset);
  if (found == presets().end()) throw UsageError("train: unknown preset '" + preset + "' (cpu | paper)");
  const Preset& p = found->second;
  TrainOptions r = *this;
  orPreset(r.channels, p.channels);
  orPreset(r.blocks, r.partsIn ? p.blocks : p.uvBlocks);
  orPreset(r.kernel, p.kernel);
  orPreset(r.discriminatorChannels, p.discriminatorChannels);
  orPreset(r.triplets, p.triplets);
  orPreset(r.phase1, p.phase1);
  orPreset(r.phase2, p.phase2);
  orPreset(r.phase3, p.phase3);
  orPreset(r.rate, p.rate);
  orPreset(r.phase3Rate, p.phase3Rate);
  orPreset(r.imageGradientFloor, p.imageGradientFloor);
  orPreset(r.decayFrom, p.decayFrom);
  if (!r.partsIn) r.partSkip = 0;  // it adds the input's parts
  r.adam.rate = r.rate;
  const bool meanPossible = r.context >= 1 && r.partsIn;
  if (r.uvBase == UvBase::Auto) r.uvBase = meanPossible ? UvBase::Mean : UvBase::Frame;
  if (r.uvBase == UvBase::Mean && !meanPossible)
    throw UsageError(
        "--uv-base mean needs --context 1 or more and --input iuv (it averages over the frames of one part)");
  if (r.kernel % 2 == 0) throw UsageError("--kernel must be odd, not " + std::to_string(r.kernel));
  if (r.crop >> r.discriminatorBlocks < 1)
    throw UsageError("--crop " + std::to_string(r.crop) + " is too small for " + std::to_string(r.discriminatorBlocks) +
                     " discriminator blocks");
  return r;
}

GeneratorShape TrainOptions::generatorShape() const {
  GeneratorShape s;
  s.channels = channels;
  s.blocks = blocks;
  s.kernel = kernel;
  s.slope = slope;
  s.partSkip = partSkip;
  s.partsIn = partsIn;
  s.context = context;
  s.meanBase = uvBase == UvBase::Mean;
  return s;
}

DiscriminatorShape TrainOptions::discriminatorShape(int inputChannels) const {
  DiscriminatorShape s;
  s.inputChannels = inputChannels;
  s.channels = discriminatorChannels;
  s.blocks = discriminatorBlocks;
  s.kernel = discriminatorKernel;
  return s;
}

int TrainOptions::totalSteps() const { return usesImages() ? phase1 + phase2 + phase3 : phase1; }

double TrainOptions::rateAt(int phase, int inPhase) const {
  if (phase == 3) return phase3Rate;
  const double start = decayFrom * phase1;
  if (phase == 2 || inPhase <= start) return rate;
  return rate * std::pow(phase3Rate / rate, (inPhase - start) / (phase1 - start));
}

std::pair<int, int> TrainOptions::phaseOf(int step) const {
  if (step <= phase1 || !usesImages()) return {1, step};
  if (step <= phase1 + phase2) return {2, step - phase1};
  return {3, step - phase1 - phase2};
}

namespace {
// T_o as the render takes it: 3 x TH x TW, B, G, R.
Tensor atlasTensor(TensorPool& pool, const cv::Mat& atlas) {
  HostTensor t{{3, atlas.rows, atlas.cols}, std::vector<float>(size_t(3) * atlas.rows * atlas.cols)};
  for (int y = 0; y < atlas.rows; ++y)
    for (int x = 0; x < atlas.cols; ++x) {
      const cv::Vec4f c = atlas.at<cv::Vec4f>(y, x);
      for (int k = 0; k < 3; ++k) t.data[(size_t(k) * atlas.rows + y) * atlas.cols + x] = c[k];
    }
  return Tensor::fromHost(pool, t);
}
}  // namespace

// One copy of everything a shard needs, on one device.
struct Trainer::Replica {
  std::unique_ptr<TensorPool> pool;
  std::unique_ptr<TrainingSet> data;
  Tensor atlas;
  AtlasLayout layout = AtlasLayout::densePose(8);
  std::unique_ptr<Generator> g;
  std::unique_ptr<Discriminator> spatial, temporal, image;
  std::unique_ptr<PhaseOne> one;
  std::unique_ptr<ImageTerms> imageTerms;
  std::unique_ptr<PhaseTwo> two;
  std::unique_ptr<PhaseThree> three;
  TripletBatch batch;  // its shard of the step in progress
};

namespace {
DataParallel shardsOf(const TrainOptions& options) {
  if (options.shards < 1 || options.shards > options.triplets)
    throw UsageError("--shards " + std::to_string(options.shards) + ": between 1 and --triplets (" +
                     std::to_string(options.triplets) + ")");
  return DataParallel(options.triplets, options.shards);
}
}  // namespace

Trainer::Trainer(const std::vector<Device*>& devices, const TrainOptions& options, const TrainingData& data)
    : options_(options), parallel_(shardsOf(options)) {
  if (devices.empty()) throw Error("trainer: no device");
  if (options.usesImages() && data.atlas.empty()) throw Error("trainer: v3 needs T_o for its image terms");
  for (int r = 0; r < options.shards; ++r) {
    auto rep = std::make_unique<Replica>();
    rep->pool = std::make_unique<TensorPool>(*devices[r % devices.size()]);
    rep->data = std::make_unique<TrainingSet>(*rep->pool, data.raw, data.target, options.every, options.partsIn,
                                              data.inputMap, options.context);
    rep->data->drawOnPerson(options.cropPerson);
    if (options.usesImages()) {
      rep->data->addFrames(data.frames, data.frameNames);
      rep->atlas = atlasTensor(*rep->pool, data.atlas);
      rep->layout = AtlasLayout::fromAtlasSize(data.atlas.size(), "T_o");
    }
    SplitMix64 seeds{options.seed};  // every replica starts from the same weights
    rep->g = std::make_unique<Generator>(*rep->pool, options.generatorShape(), seeds.next());
    if (options.identityStart) rep->g->zeroUvResidual();
    rep->spatial = std::make_unique<Discriminator>(*rep->pool, options.discriminatorShape(2), seeds.next());
    rep->temporal = std::make_unique<Discriminator>(*rep->pool, options.discriminatorShape(6), seeds.next());
    rep->image =
        std::make_unique<Discriminator>(*rep->pool, options.discriminatorShape(3 * kRenderChannels), seeds.next());
    replicas_.push_back(std::move(rep));
  }
  enterPhase(1);
}

Trainer::~Trainer() = default;

Generator& Trainer::generator() { return *replicas_.front()->g; }
TensorPool& Trainer::pool() { return *replicas_.front()->pool; }

void Trainer::enterPhase(int phase) {
  phase_ = phase;
  AdamOptions rate = options_.adam;
  rate.rate = options_.rateAt(phase, 1);  // step() sets each step's (rateAt, the one place it is decided)
  for (auto& r : replicas_) {
    r->three.reset();
    r->two.reset();
    r->imageTerms.reset();
    r->one.reset();
    if (phase != 2)
      r->one = std::make_unique<PhaseOne>(*r->pool, *r->g, *r->spatial, *r->temporal, rate, options_.variant,
                                          options_.foregroundUvLoss);
    if (phase == 1) continue;
    r->imageTerms = std::make_unique<ImageTerms>(*r->pool, *r->image, r->atlas, r->layout, rate);
    if (phase == 2)
      r->two = std::make_unique<PhaseTwo>(*r->pool, *r->g, *r->imageTerms);
    else
      r->three =
          std::make_unique<PhaseThree>(*r->pool, *r->g, *r->one, *r->imageTerms, rate, options_.imageGradientFloor);
  }
}

void Trainer::together(const std::function<void(Replica&)>& compute, const ModelsOf& models,
                       const std::function<void(Replica&)>& apply) {
  parallel_.step([&](int shard) { compute(*replicas_[shard]); }, [&](int shard) { return models(*replicas_[shard]); },
                 [&] { apply(*replicas_.front()); });
}

void Trainer::step() {
  const int s = steps_ + 1;
  const auto [phase, inPhase] = options_.phaseOf(s);
  if (phase != phase_) enterPhase(phase);
  const double rate = options_.rateAt(phase, inPhase);
  for (auto& r : replicas_)
    for (auto& [prefix, adam] : optimizers(*r)) adam->setRate(rate);
  SplitMix64 mix{options_.seed ^ (uint64_t(s) * 0xD1B54A32D192ED03ull)};
  const uint64_t seed = mix.next();
  for (int k = 0; k < parallel_.shards(); ++k) {
    Replica& r = *replicas_[k];
    r.batch = r.data->batch(seed, options_.triplets, options_.crop, parallel_.first(k), parallel_.count(k),
                            options_.transforms);
  }
  const LossSchedule schedule = options_.scheduleAt(phase, inPhase);
  const ModelsOf gAndSpatial = [](Replica& r) { return std::vector<Model*>{r.g.get(), r.spatial.get()}; };
  const ModelsOf temporal = [](Replica& r) { return std::vector<Model*>{r.temporal.get()}; };
  const ModelsOf gAndImage = [](Replica& r) { return std::vector<Model*>{r.g.get(), r.image.get()}; };
  const ModelsOf image = [](Replica& r) { return std::vector<Model*>{r.image.get()}; };
  if (phase == 2) {
    together([](Replica& r) { r.two->gradients(r.batch); }, image,
             [](Replica& r) { r.imageTerms->applyDiscriminator(); });
  } else {
    together([&](Replica& r) { r.one->generatorGradients(r.batch, schedule); }, gAndSpatial,
             [](Replica& r) { r.one->applyGenerator(); });
    if (phase == 3)
      together([&](Replica& r) { r.three->imageGradients(r.batch, schedule); }, gAndImage,
               [](Replica& r) { r.three->applyImage(); });
    if (options_.variant != Variant::V1)
      together([](Replica& r) { r.one->temporalGradients(r.batch); }, temporal,
               [](Replica& r) { r.one->applyTemporal(); });
  }
  steps_ = s;
}

std::vector<double> Trainer::losses() {
  const std::vector<LossColumn>& table = lossColumnTable();
  std::vector<double> v(table.size(), NAN);
  for (size_t r = 0; r < replicas_.size(); ++r) {
    const Replica& rep = *replicas_[r];
    const bool phaseOne = rep.one && rep.one->steps() > 0;
    for (size_t c = 0; c < table.size(); ++c) {
      const Tensor* t = table[c].phaseOne && phaseOne      ? &(rep.one->losses().*table[c].phaseOne)
                        : table[c].image && rep.imageTerms ? &((*rep.imageTerms).*table[c].image)()
                                                           : nullptr;
      if (!t) continue;
      const double value = t->count() == 0 ? NAN : double(const_cast<Tensor&>(*t).download()[0]);
      v[c] = (std::isnan(v[c]) ? 0 : v[c]) + parallel_.share(int(r)) * value;
    }
  }
  Replica& first = *replicas_.front();
  if (first.three && first.three->imageAdam().steps() > 0)
    v[columnOf("image_gradient_kept")] = first.three->keptFraction();
  return v;
}

namespace {
std::vector<std::pair<std::string, Model*>> modelsByPrefix(Generator& g, Discriminator& spatial,
                                                           Discriminator& temporal, Discriminator& image) {
  return {{"g.", &g}, {"ds.", &spatial}, {"dt.", &temporal}, {"dimg.", &image}};
}
}  // namespace

void Trainer::save(Checkpoint& checkpoint) {
  Replica& r = *replicas_.front();
  for (auto& [prefix, model] : modelsByPrefix(*r.g, *r.spatial, *r.temporal, *r.image))
    saveWeights(*model, checkpoint, prefix);
  for (auto& [prefix, adam] : optimizers(r)) adam->save(checkpoint, "adam." + prefix);
  checkpoint.metadata["step"] = std::to_string(steps_);
  checkpoint.metadata["phase"] = std::to_string(phase_);
}

void Trainer::load(const Checkpoint& checkpoint, const fs::path& file) {
  const auto found = checkpoint.metadata.find("step");
  int step = -1;
  if (found != checkpoint.metadata.end()) {
    try {
      step = std::stoi(found->second);
    } catch (const std::exception&) {
    }
  }
  if (step < 0 || step > options_.totalSteps())
    throw InputError(file.string(), "no training step in its metadata, or one beyond this training's " +
                                        std::to_string(options_.totalSteps()) + " steps");
  const int phase = options_.phaseOf(std::max(step, 1)).first;
  const int before = phase_;
  if (phase != phase_) enterPhase(phase);
  Replica& r = *replicas_.front();
  const auto models = modelsByPrefix(*r.g, *r.spatial, *r.temporal, *r.image);
  std::map<std::string, std::vector<int64_t>> expected;
  for (auto& [prefix, model] : models) expected.merge(weightShapes(*model, prefix));
  for (auto& [prefix, adam] : optimizers(r)) expected.merge(adam->stateShapes("adam." + prefix));
  try {
    checkCheckpointShapes(file, checkpoint, expected);
  } catch (...) {
    if (phase != before) enterPhase(before);
    throw;
  }
  for (auto& [prefix, model] : models) loadWeights(*model, checkpoint, file, prefix);
  for (auto& [prefix, adam] : optimizers(r)) adam->load(checkpoint, file, "adam." + prefix);
  parallel_.broadcast([&](int shard) {  // the other replicas start from the same weights
    Replica& o = *replicas_[shard];
    std::vector<Model*> all;
    for (auto& [prefix, model] : modelsByPrefix(*o.g, *o.spatial, *o.temporal, *o.image)) all.push_back(model);
    return all;
  });
  steps_ = step;
}

std::vector<std::pair<std::string, Adam*>> Trainer::optimizers(Replica& r) {
  std::vector<std::pair<std::string, Adam*>> o;
  if (r.one) o = r.one->optimizers();
  if (r.imageTerms) o.emplace_back("dimg.", &r.imageTerms->adam());
  if (r.three) o.emplace_back("gimg.", &r.three->imageAdam());
  return o;
}

}  // namespace tuv
