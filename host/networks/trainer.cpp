#include "host/networks/trainer.hpp"

#include <cmath>
#include <map>

#include "host/core/errors.hpp"
#include "host/nn/init.hpp"

namespace tuv {

namespace {
struct Preset {
  int channels, blocks, kernel, discriminatorChannels, triplets, phase1, phase2, phase3;
  double rate, phase3Rate;
};
const std::map<std::string, Preset>& presets() {
  // cpu: about 25 minutes on 2 cores (README, "Training"); paper: the paper's networks and steps.
  static const std::map<std::string, Preset> p{{"paper", {128, 30, 7, 128, 32, 50000, 50000, 100000, 1e-5, 1e-6}},
                                               {"cpu", {32, 6, 5, 32, 8, 1800, 150, 350, 2e-4, 2e-5}}};
  return p;
}
template <class T>
void orPreset(T& value, T preset) {
  if (value == 0) value = preset;
}
}  // namespace

void LossWeights::declare(ParamTable& t) {
  const Range r = Range::between(0, 1e6);
  const std::string x = " (x the official weight)";
  t.add("lambda_l2", l2, "the U, V L2 term" + x, r);
  t.add("lambda_gradient", gradient, "the U, V gradient loss" + x, r);
  t.add("lambda_ce", crossEntropy, "the part cross-entropy" + x, r);
  t.add("lambda_gan_s", spatialGan, "G's term of D_s" + x, r);
  t.add("lambda_gan_t", temporalGan, "G's term of D_t (v2, v3)" + x, r);
  t.add("lambda_smooth", smoothness, "the U, V smoothness terms (v2, v3)" + x, r);
  t.add("lambda_img_l2", imageL2, "phase 3's image L2 term" + x, r);
  t.add("lambda_gan_img", imageGan, "phase 3: G's term of D_img" + x, r);
  t.add("schedule_every", scheduleEvery, "steps between the loss schedule's updates (the official 2000)",
        Range::between(1, 10000000));
}

LossSchedule LossWeights::apply(LossSchedule s) const {
  s.l2 *= l2;
  s.gradient *= gradient;
  s.crossEntropy *= crossEntropy;
  s.uv *= spatialGan;
  s.temporal *= temporalGan;
  s.smoothness *= smoothness;
  s.imageL2 *= imageL2;
  s.image *= imageGan;
  return s;
}

LossSchedule TrainOptions::scheduleAt(int phase, int inPhase) const {
  const int every = weights.scheduleEvery;
  return weights.apply(phase == 3 ? LossSchedule::phaseThreeAtStep(inPhase, every)
                                  : LossSchedule::atStep(inPhase, every));
}

void TrainOptions::declare(ParamTable& t) {
  t.add("preset", preset, "network sizes and steps: cpu (2 cores, minutes) or paper (the paper's)", {"cpu", "paper"});
  t.addChoice("variant", variant,
              "the paper's ablations: v1 = L2 + D_s; v2 = v1 + smoothness + D_t; v3 = all, image terms",
              {{"v3", Variant::V3}, {"v2", Variant::V2}, {"v1", Variant::V1}});
  const std::string fromPreset = " (0 = the preset's)";
  t.add("channels", channels, "G's channels" + fromPreset, Range::between(0, 1024));
  t.add("blocks", blocks, "G's residual blocks" + fromPreset, Range::between(0, 200));
  t.add("kernel", kernel, "G's kernel size, odd" + fromPreset, Range::between(0, 15));
  t.add("d_channels", discriminatorChannels, "the discriminators' channels" + fromPreset, Range::between(0, 1024));
  t.add("d_blocks", discriminatorBlocks, "the discriminators' stride-2 blocks", Range::between(1, 8));
  t.add("triplets", triplets, "triplets per batch" + fromPreset, Range::between(0, 4096));
  t.add("crop", crop, "crop size in pixels (after --every)", Range::between(8, 1024));
  t.add("every", every, "train and infer at every k-th pixel (the official: 4 on 940x720 frames)",
        Range::between(1, 16));
  t.add("phase1", phase1, "steps of phase 1 (G, D_s, D_t)" + fromPreset, Range::between(0, 10000000));
  t.add("phase2", phase2, "steps of phase 2 (D_img alone; v3)" + fromPreset, Range::between(0, 10000000));
  t.add("phase3", phase3, "steps of phase 3 (everything; v3)" + fromPreset, Range::between(0, 10000000));
  t.add("rate", rate, "Adam's learning rate in phases 1 and 2" + fromPreset, Range::between(0, 1));
  adam.declare(t, false);
  t.add("phase3_rate", phase3Rate, "Adam's learning rate in phase 3" + fromPreset, Range::between(0, 1));
  t.add("image_gradient_floor", imageGradientFloor,
        "phase 3: G's image-term gradients under this in magnitude are zeroed (the official 100)",
        Range::between(0, 1e9));
  weights.declare(t);
  t.add("seed", seed, "seed of the weights and of every batch");
}

TrainOptions TrainOptions::resolved() const {
  const auto found = presets().find(preset);
  if (found == presets().end()) throw UsageError("train: unknown preset '" + preset + "' (cpu | paper)");
  const Preset& p = found->second;
  TrainOptions r = *this;
  orPreset(r.channels, p.channels);
  orPreset(r.blocks, p.blocks);
  orPreset(r.kernel, p.kernel);
  orPreset(r.discriminatorChannels, p.discriminatorChannels);
  orPreset(r.triplets, p.triplets);
  orPreset(r.phase1, p.phase1);
  orPreset(r.phase2, p.phase2);
  orPreset(r.phase3, p.phase3);
  orPreset(r.rate, p.rate);
  orPreset(r.phase3Rate, p.phase3Rate);
  r.adam.rate = r.rate;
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
  return s;
}

DiscriminatorShape TrainOptions::discriminatorShape(int inputChannels) const {
  DiscriminatorShape s;
  s.inputChannels = inputChannels;
  s.channels = discriminatorChannels;
  s.blocks = discriminatorBlocks;
  return s;
}

int TrainOptions::totalSteps() const { return usesImages() ? phase1 + phase2 + phase3 : phase1; }

std::pair<int, int> TrainOptions::phaseOf(int step) const {
  if (step <= phase1 || !usesImages()) return {1, step};
  if (step <= phase1 + phase2) return {2, step - phase1};
  return {3, step - phase1 - phase2};
}

Trainer::Trainer(TensorPool& pool, const TrainOptions& options, TrainingSet& data, const Tensor* texture,
                 const AtlasLayout& atlas)
    : pool_(pool), options_(options), data_(data), texture_(texture), atlas_(atlas) {
  if (options.usesImages() && texture == nullptr) throw Error("trainer: v3 needs T_o for its image terms");
  SplitMix64 seeds{options.seed};
  g_ = std::make_unique<Generator>(pool, options.generatorShape(), seeds.next());
  spatial_ = std::make_unique<Discriminator>(pool, options.discriminatorShape(2), seeds.next());
  temporal_ = std::make_unique<Discriminator>(pool, options.discriminatorShape(6), seeds.next());
  image_ = std::make_unique<Discriminator>(pool, options.discriminatorShape(3 * kRenderChannels), seeds.next());
  enterPhase(1);
}

Trainer::~Trainer() = default;

void Trainer::enterPhase(int phase) {
  three_.reset();
  two_.reset();
  imageTerms_.reset();
  one_.reset();
  phase_ = phase;
  AdamOptions rate = options_.adam;
  if (phase == 3) rate.rate = options_.phase3Rate;
  if (phase != 2) one_ = std::make_unique<PhaseOne>(pool_, *g_, *spatial_, *temporal_, rate, options_.variant);
  if (phase == 1) return;
  imageTerms_ = std::make_unique<ImageTerms>(pool_, *image_, *texture_, atlas_, rate);
  if (phase == 2)
    two_ = std::make_unique<PhaseTwo>(pool_, *g_, *imageTerms_);
  else
    three_ = std::make_unique<PhaseThree>(pool_, *g_, *one_, *imageTerms_, rate, options_.imageGradientFloor);
}

void Trainer::step() {
  const int s = steps_ + 1;
  const auto [phase, inPhase] = options_.phaseOf(s);
  if (phase != phase_) enterPhase(phase);
  SplitMix64 mix{options_.seed ^ (uint64_t(s) * 0xD1B54A32D192ED03ull)};
  const TripletBatch batch = data_.batch(mix.next(), options_.triplets, options_.crop);
  if (phase == 1)
    one_->step(batch, options_.scheduleAt(1, inPhase));
  else if (phase == 2)
    two_->step(batch);
  else
    three_->step(batch, options_.scheduleAt(3, inPhase));
  steps_ = s;
}

const std::vector<std::string>& Trainer::lossColumns() {
  static const std::vector<std::string> c{
      "l2",  "gradient", "cross_entropy", "smooth_spatial", "smooth_temporal", "smooth_second",      "gan_s", "gan_t",
      "d_s", "d_t",      "image_l2",      "gan_img",        "d_img",           "image_gradient_kept"};
  return c;
}

std::vector<double> Trainer::losses() {
  std::vector<double> v(lossColumns().size(), NAN);
  auto read = [](const Tensor& t) { return t.count() == 0 ? NAN : double(const_cast<Tensor&>(t).download()[0]); };
  if (one_ && one_->steps() > 0) {
    const PhaseOneLosses& l = one_->losses();
    const Tensor* terms[] = {&l.l2,
                             &l.gradient,
                             &l.crossEntropy,
                             &l.spatialSmoothness,
                             &l.temporalSmoothness,
                             &l.secondOrderSmoothness,
                             &l.ganSpatial,
                             &l.ganTemporal,
                             &l.discSpatial,
                             &l.discTemporal};
    for (size_t i = 0; i < 10; ++i) v[i] = read(*terms[i]);
  }
  if (imageTerms_) {
    v[10] = read(imageTerms_->imageL2());
    v[11] = read(imageTerms_->ganImage());
    v[12] = read(imageTerms_->discriminatorLoss());
  }
  if (three_ && three_->imageAdam().steps() > 0) {
    v[13] = three_->keptFraction();  // of G's image gradients, over the floor
  }
  return v;
}

std::vector<std::pair<std::string, Model*>> Trainer::models() {
  return {{"g.", g_.get()}, {"ds.", spatial_.get()}, {"dt.", temporal_.get()}, {"dimg.", image_.get()}};
}

std::vector<std::pair<std::string, Adam*>> Trainer::optimizers() {
  std::vector<std::pair<std::string, Adam*>> o;
  if (one_) o = one_->optimizers();
  if (imageTerms_) o.emplace_back("dimg.", &imageTerms_->adam());
  if (three_) o.emplace_back("gimg.", &three_->imageAdam());
  return o;
}

void Trainer::save(Checkpoint& checkpoint) {
  for (auto& [prefix, model] : models()) saveWeights(*model, checkpoint, prefix);
  for (auto& [prefix, adam] : optimizers()) adam->save(checkpoint, "adam." + prefix);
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
  std::map<std::string, std::vector<int64_t>> expected;
  for (auto& [prefix, model] : models()) expected.merge(weightShapes(*model, prefix));
  for (auto& [prefix, adam] : optimizers()) expected.merge(adam->stateShapes("adam." + prefix));
  try {
    checkCheckpointShapes(file, checkpoint, expected);
  } catch (...) {
    if (phase != before) enterPhase(before);
    throw;
  }
  for (auto& [prefix, model] : models()) loadWeights(*model, checkpoint, file, prefix);
  for (auto& [prefix, adam] : optimizers()) adam->load(checkpoint, file, "adam." + prefix);
  steps_ = step;
}

}  // namespace tuv
