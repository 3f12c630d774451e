// The training schedule (host/networks/trainer.hpp) and P^g on whole maps
// (host/networks/inference.hpp): presets and phases; save -> load -> continue across the phase
// boundaries gives the bits of a run never stopped; another shape is refused and changes nothing;
// the sub-grids and tiles of inference give what one forward of each sub-grid gives; the
// receptive radius is exact.
#include <catch2/catch.hpp>

#include <cstring>
#include <map>
#include <set>

#include "host/core/errors.hpp"

#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"
#include "host/networks/inference.hpp"
#include "host/networks/trainer.hpp"
#include "tests/helpers.hpp"
#include "tests/networks/checks.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
constexpr int kTile = 8;

// A w x h raw IUV of uniform noise: any part 0..24 and any U, V at every pixel.
UvMap noiseIuv(int w, int h, uint64_t seed) {
  UvMap raw(w, h);
  const std::vector<float> noise = randomFloats(size_t(3) * w * h, seed, 0, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t p = size_t(y) * w + x;
      raw.part.at<uint8_t>(y, x) = static_cast<uint8_t>(noise[p] * 25);
      raw.uv.at<cv::Vec2f>(y, x) = {noise[w * h + p], noise[2 * w * h + p]};
    }
  return raw;
}

TrainOptions tinyOptions() {
  TrainOptions o;
  o.channels = 8;
  o.blocks = 1;
  o.kernel = 3;
  o.discriminatorChannels = 8;
  o.discriminatorBlocks = 2;
  o.triplets = 2;
  o.crop = 16;
  o.every = 2;
  o.phase1 = 3;
  o.phase2 = 2;
  o.phase3 = 3;
  o.rate = 1e-3;
  o.phase3Rate = 1e-4;
  o.imageGradientFloor = 0.01;  // the tiny net's image gradients are far under the official 100
  return o.resolved();
}

struct Data {
  fs::path dir;
  std::vector<fs::path> raw, target, frames;
  explicit Data(const std::string& name) : dir(makeSynth(freshDir(name), 5, 64, kTile)) {
    raw = listIuvFiles(dir / "iuv");
    target = listIuvFiles(dir / "gt" / "iuv");
    for (const auto& e : fs::directory_iterator(dir / "frames")) frames.push_back(e.path());
    naturalSort(frames);
  }
};

// The host data of a trainer: the files, the frames, a random atlas of kTile.
TrainingData trainingData(const Data& d) {
  TrainingData t{d.raw, d.target, {}, {}, {}};
  for (const fs::path& f : d.frames) {
    t.frames.push_back(readImage(f));
    t.frameNames.push_back(f.string());
  }
  const AtlasLayout atlas = AtlasLayout::densePose(kTile);
  t.atlas = cv::Mat(atlas.height(), atlas.width(), CV_32FC4);
  const std::vector<float> v = randomFloats(t.atlas.total() * 4, 5, 0, 1);
  std::memcpy(t.atlas.data, v.data(), v.size() * sizeof(float));
  return t;
}

}  // namespace

TEST_CASE("trainer: presets fill what is 0, and the phases follow each other", "[nn]") {
  TrainOptions o;
  const TrainOptions cpu = o.resolved();
  CHECK(cpu.channels == 32);
  CHECK(cpu.blocks == 6);
  o.preset = "paper";
  o.blocks = 3;
  const TrainOptions paper = o.resolved();
  CHECK(paper.channels == 128);
  CHECK(paper.blocks == 3);   // a flag wins over the preset
  CHECK(cpu.decayFrom == 1);  // both at the official's constant rate
  CHECK(paper.decayFrom == 1);
  CHECK(cpu.generatorShape().slope == 0.2);  // the official's, and a flag's when given
  TrainOptions leaky = cpu;
  leaky.slope = 0.1;
  CHECK(leaky.generatorShape().slope == 0.1);
  CHECK(cpu.generatorShape().partSkip == 6);  // both copy the raw part map at the start
  CHECK(paper.generatorShape().partSkip == 6);
  CHECK(cpu.context == 2);  // --uv-base auto: the mean of the context's frames, where there is one
  CHECK(cpu.generatorShape().meanBase);
  TrainOptions single = o;
  single.context = 0;
  CHECK(single.resolved().uvBase == UvBase::Frame);
  single.uvBase = UvBase::Mean;  // asked for, it is refused rather than dropped
  CHECK_THROWS_WITH(single.resolved(), Catch::Contains("--uv-base mean needs --context"));
  o.partsIn = false;  // --input uv: no parts in the input, so no part skip
  CHECK(o.resolved().generatorShape().partSkip == 0);
  CHECK(o.resolved().generatorShape().inputChannels() == 2 * 5);  // U, V of frames t-2..t+2, the default context
  CHECK(o.resolved().uvBase == UvBase::Frame);                    // auto: no parts to average within
  CHECK(o.resolved().blocks == 3);                                // the flag's
  o.blocks = 0;
  CHECK(o.resolved().blocks == 20);  // the paper's G for SMPL input
  o.partsIn = true;
  CHECK(cpu.scheduleAt(1, 1)[Term::CrossEntropy] == 10);  // both weigh the part cross-entropy x10
  CHECK(paper.scheduleAt(1, 1)[Term::CrossEntropy] == 10);
  CHECK(paper.totalSteps() == 50000 + 50000 + 100000);
  CHECK(paper.phaseOf(50000) == std::pair{1, 50000});
  CHECK(paper.phaseOf(50001) == std::pair{2, 1});
  CHECK(paper.phaseOf(100001) == std::pair{3, 1});
  o.variant = Variant::V2;
  CHECK(o.resolved().totalSteps() == 50000);  // no image terms: phase 1 alone
  o.preset = "gpu";
  CHECK_THROWS_AS(o.resolved(), UsageError);
  o.preset = "cpu";
  o.kernel = 4;
  CHECK_THROWS_WITH(o.resolved(), Catch::Contains("odd"));
}

TEST_CASE("loss terms: one table gives the flags, what older folders were trained with, and the columns", "[nn]") {
  LossWeights w;
  ParamTable table;
  w.declare(table);
  const nlohmann::json values = table.values({""}), keyed = table.keyValues({""});
  std::set<std::string> flags, columns;
  for (const LossTerm& t : lossTerms()) {
    INFO("term " << int(t.term));
    if (t.relativeTo != Term::Count) CHECK(int(t.relativeTo) < int(t.term));  // LossSchedule::at reads it first
    for (const LossColumn& c : t.columns) CHECK(columns.insert(c.name).second);
    if (!t.flag) continue;
    const std::string key = std::string("lambda_") + t.flag;
    CHECK(flags.insert(key).second);
    CHECK(values.at(key) == t.multiplier);
    CHECK(keyed.contains(key) == (t.older != t.multiplier));  // a term added off: keyed once changed
  }
  for (const char* key : {"lambda_l2", "lambda_ce", "lambda_ce_change", "lambda_smooth", "lambda_gan_img",
                          "lambda_temporal_l2"})  // model folders hold these keys
    CHECK(flags.count(key) == 1);
  CHECK(lossColumns().size() == columns.size());
  CHECK(lossColumns().front() == "l2");
  CHECK(lossProgressTerms()[columnOf("smooth_second")] == "smooth");
  CHECK_THROWS_AS(columnOf("nothing"), Error);
  const auto older = LossWeights::olderValues();
  const std::map<std::string, double> before(older.begin(), older.end());
  CHECK(before.at("lambda_ce") == 1);  // the official's, before the default of 10
  CHECK(before.at("lambda_temporal_l2") == 0);
  CHECK(before.count("lambda_l2") == 0);  // always there
}

TEST_CASE("trainer: the loss weights multiply the official schedule, and reach the step", "[nn]") {
  namespace ol = official_loss;
  TrainOptions o;
  const LossSchedule plain = o.scheduleAt(1, 4000), official = LossSchedule::official(1, 4000);
  CHECK(plain[Term::L2] == official[Term::L2]);
  CHECK(plain[Term::TemporalGan] == official[Term::TemporalGan]);
  CHECK(plain[Term::CrossEntropy] == 10 * official[Term::CrossEntropy]);  // the default multiplier
  CHECK(plain[Term::TemporalL2] == 100 * plain[Term::L2]);                // x the L2's weight
  o.weights[Term::L2] = 2;
  o.weights[Term::CrossEntropy] = 3;
  o.weights[Term::ImageGan] = 0.5;
  o.weights.schedule.every = 10;
  CHECK(o.scheduleAt(1, 10)[Term::L2] == Approx(ol::kUvL2 * 2 * 0.99));                // one update after 10 steps
  CHECK(o.scheduleAt(1, 10)[Term::TemporalL2] == Approx(ol::kUvL2 * 2 * 0.99 * 100));  // follows the L2
  o.weights.schedule.decay = 0.5;
  o.weights.schedule.growth = 2;
  CHECK(o.scheduleAt(1, 10)[Term::L2] == Approx(ol::kUvL2 * 2 * 0.5));
  CHECK(o.scheduleAt(1, 20)[Term::L2] == Approx(ol::kUvL2 * 2 * 0.3));  // floored as the official
  CHECK(o.scheduleAt(1, 10)[Term::TemporalGan] == Approx(ol::kGan * 0.1 * 2));
  CHECK(o.scheduleAt(3, 10)[Term::ImageGan] == Approx(ol::kImageGan * 1 * 0.5));  // 0.8 x 2 capped at 1
  o.weights.schedule = {};
  o.weights.schedule.every = 10;
  CHECK(o.scheduleAt(1, 10)[Term::CrossEntropy] == 3);
  CHECK(o.scheduleAt(3, 1)[Term::ImageGan] == Approx(ol::kImageGan * 0.8 * 0.5));

  const Data data("trainer_weights");
  TensorPool pool(testDevice());
  std::vector<float> g[2];
  for (int k = 0; k < 2; ++k) {
    TrainOptions t = tinyOptions();
    t.weights[Term::CrossEntropy] = k;  // 0: no part cross-entropy
    Trainer trainer({&pool.device()}, t, trainingData(data));
    trainer.step();
    g[k] = flatWeights(trainer.generator());
  }
  CHECK(g[0] != g[1]);
}

TEST_CASE("trainer: f's ranges and the discriminators' kernel reach the networks", "[nn]") {
  const Data data("trainer_f_ranges");
  TensorPool pool(testDevice());
  auto afterOneStep = [&](const TrainOptions& o) {
    Trainer trainer({&pool.device()}, o, trainingData(data));
    trainer.step();
    Checkpoint c;
    trainer.save(c);
    return c.tensors;
  };
  const TrainOptions official = tinyOptions();
  TrainOptions still = official;
  still.transforms = {0, 0, 0};  // real triplets: one frame three times
  const auto a = afterOneStep(official), b = afterOneStep(still);
  CHECK(a.at("dt.input.weight").data != b.at("dt.input.weight").data);
  CHECK(a.at("ds.input.weight").data == b.at("ds.input.weight").data);  // D_s never sees them
  TrainOptions odd = official;
  odd.discriminatorKernel = 3;
  const auto c = afterOneStep(odd);
  CHECK(c.at("dt.input.weight").shape == std::vector<int64_t>{8, 6, 3, 3});
  CHECK(a.at("dt.input.weight").shape == std::vector<int64_t>{8, 6, 4, 4});
}

TEST_CASE("trainer: phase 1's rate falls geometrically after --decay-from to phase 3's, and reaches Adam", "[nn]") {
  TrainOptions o;
  o.phase1 = 100;
  o.rate = 1e-3;
  o.phase3Rate = 1e-5;
  o.decayFrom = 0.5;
  o = o.resolved();
  CHECK(o.rateAt(1, 1) == 1e-3);
  CHECK(o.rateAt(1, 50) == 1e-3);
  CHECK(o.rateAt(1, 75) == Approx(1e-4));  // halfway down, on a log scale
  CHECK(o.rateAt(1, 100) == Approx(1e-5));
  CHECK(o.rateAt(2, 1) == 1e-3);  // D_img alone, from scratch
  CHECK(o.rateAt(3, 1) == 1e-5);
  o.decayFrom = 1;  // the official's constant rate
  CHECK(o.rateAt(1, 100) == 1e-3);

  const Data data("trainer_decay");
  TensorPool pool(testDevice());
  std::vector<float> g[2];
  for (int k = 0; k < 2; ++k) {
    TrainOptions t = tinyOptions();
    t.decayFrom = k == 0 ? 1 : 0.01;  // falls from the first step on
    Trainer trainer({&pool.device()}, t, trainingData(data));
    for (int s = 0; s < 3; ++s) trainer.step();
    g[k] = flatWeights(trainer.generator());
  }
  CHECK(g[0] != g[1]);
}

TEST_CASE("trainer: save -> load -> continue across the phases gives the bits of a run never stopped", "[nn]") {
  const Data data("trainer_resume");
  TensorPool pool(testDevice());
  const TrainOptions o = tinyOptions();
  std::vector<float> straight;
  {
    Trainer t({&pool.device()}, o, trainingData(data));
    while (t.steps() < o.totalSteps()) t.step();
    CHECK(t.phase() == 3);
    straight = flatWeights(t.generator());
    const std::vector<double> losses = t.losses();
    CHECK(std::isfinite(losses[columnOf("l2")]));
    CHECK(std::isfinite(losses[columnOf("d_img")]));
  }
  // Stopped after each step in turn, even at the ends of phases 1 and 2.
  for (int stop = 1; stop < o.totalSteps(); ++stop) {
    Checkpoint c;
    {
      Trainer t({&pool.device()}, o, trainingData(data));
      while (t.steps() < stop) t.step();
      t.save(c);
    }
    Trainer t({&pool.device()}, o, trainingData(data));
    t.load(c, "memory");
    CHECK(t.steps() == stop);
    while (t.steps() < o.totalSteps()) t.step();
    INFO("stopped after step " << stop);
    CHECK(flatWeights(t.generator()) == straight);
  }
}

TEST_CASE("trainer: two shards give the same bits on one device as on two, through all three phases", "[nn]") {
  REQUIRE(testDeviceCount() >= 2);  // tests/main.cpp: POCL_DEVICES="pthread pthread"
  const Data data("trainer_shards");
  TrainOptions o = tinyOptions();
  o.shards = 2;
  const TrainingData host = trainingData(data);
  std::vector<float> runs[2];
  std::vector<double> losses[2];
  const std::vector<Device*> devices[2] = {{&testDevice(0)}, {&testDevice(0), &testDevice(1)}};
  for (int k = 0; k < 2; ++k) {
    Trainer t(devices[k], o, host);
    while (t.steps() < o.totalSteps()) t.step();
    runs[k] = flatWeights(t.generator());
    losses[k] = t.losses();
  }
  CHECK(runs[0] == runs[1]);
  CHECK(losses[0][0] == losses[1][0]);
  {  // one shard: other bits (each shard's batch norm sees its own triplets), so two did run
    TrainOptions one = o;
    one.shards = 1;
    Trainer t(devices[0], one, host);
    while (t.steps() < one.totalSteps()) t.step();
    CHECK(flatWeights(t.generator()) != runs[0]);
  }
  // And a checkpoint of the two-shard run resumes on two devices to the same bits.
  Checkpoint c;
  {
    Trainer t(devices[0], o, host);
    for (int s = 0; s < 4; ++s) t.step();
    t.save(c);
  }
  Trainer t(devices[1], o, host);
  t.load(c, "two-shards");
  while (t.steps() < o.totalSteps()) t.step();
  CHECK(flatWeights(t.generator()) == runs[0]);
  o.shards = 3;  // more shards than the 2 triplets of a batch
  CHECK_THROWS_AS(Trainer(devices[0], o, host), UsageError);
}

TEST_CASE("trainer: a checkpoint of other shapes is refused and changes nothing", "[nn][bad-input]") {
  const Data data("trainer_refuse");
  TensorPool pool(testDevice());
  TrainOptions o = tinyOptions();
  Checkpoint c;
  {
    Trainer t({&pool.device()}, o, trainingData(data));
    t.step();
    t.save(c);
  }
  TrainOptions otherD = o;
  otherD.discriminatorKernel = 3;
  Trainer d({&pool.device()}, otherD, trainingData(data));
  CHECK_THROWS_WITH(d.load(c, "old.safetensors"), Catch::Contains("old.safetensors"));
  o.channels = 16;
  Trainer t({&pool.device()}, o, trainingData(data));
  const std::vector<float> before = flatWeights(t.generator());
  CHECK_THROWS_WITH(t.load(c, "old.safetensors"), Catch::Contains("old.safetensors"));
  CHECK(flatWeights(t.generator()) == before);
  CHECK(t.steps() == 0);
  c.metadata["step"] = "99";  // beyond the run's 8 steps
  CHECK_THROWS_WITH(t.load(c, "old.safetensors"), Catch::Contains("step"));
}

TEST_CASE("inference: a memory limit counts G's halo: the whole sub-grid when it fits, else tiles whose input fits",
          "[nn]") {
  TensorPool pool(testDevice());
  Generator g(pool, smallGenerator(8, 1), 3);
  REQUIRE(receptiveRadius(g.shape()) == 4);
  const UvMap raw = noiseIuv(37, 30, 5);
  auto same = [](const UvMap& a, const UvMap& b) {
    return cv::countNonZero(a.part != b.part) == 0 && cv::norm(a.uv, b.uv, cv::NORM_INF) == 0;
  };
  const UvMap whole = generateIuv(pool, g, raw, {1, 1 << 20});
  CHECK(same(generateIuv(pool, g, raw, {1, 1 << 20, 37 * 30}), whole));  // fits exactly: one forward
  // 14 x 14 input pixels: tiles of 6 x 6 with the halo of 4, as --tile-pixels 36 cuts them.
  CHECK(same(generateIuv(pool, g, raw, {1, 1 << 20, 14 * 14}), generateIuv(pool, g, raw, {1, 36})));
  CHECK_THROWS_WITH(generateIuv(pool, g, raw, {1, 1 << 20, 8 * 8}), Catch::Contains("halo of 4"));
}

TEST_CASE("inference: the sub-grids and the tiles give one forward of each sub-grid", "[nn]") {
  TensorPool pool(testDevice());
  GeneratorShape shape = smallGenerator(8, 1);
  shape.partsIn = GENERATE(true, false);  // DensePose's IUV in, and the SMPL-style U, V alone
  INFO("parts in " << shape.partsIn);
  Generator g(pool, shape, 3);
  const int w = 37, h = 30, every = 2;  // odd sizes: the sub-grids differ in size
  const UvMap raw = noiseIuv(w, h, 4);
  const UvMap whole = generateIuv(pool, g, raw, {every, 1 << 20});
  // Sub-grid (1, 0) by hand: G on its pixels alone.
  const int gh = h / 2, gw = (w + 1) / 2;
  std::vector<float> parts(size_t(gh) * gw), uv(size_t(2) * gh * gw);
  for (int y = 0; y < gh; ++y)
    for (int x = 0; x < gw; ++x) {
      parts[size_t(y) * gw + x] = raw.part.at<uint8_t>(1 + 2 * y, 2 * x);
      const cv::Vec2f v = raw.uv.at<cv::Vec2f>(1 + 2 * y, 2 * x);
      uv[size_t(y) * gw + x] = v[0];
      uv[size_t(gh) * gw + size_t(y) * gw + x] = v[1];
    }
  Tensor in(pool, {1, 2, gh, gw}), out(pool, {1, 27, gh, gw});
  in.upload(uv);
  if (shape.partsIn) in = rawInput(pool, parts, uv, 1, gh, gw);
  g.forward(in, out);
  const std::vector<float> o = out.download();
  const size_t plane = size_t(gh) * gw;
  size_t wrong = 0;
  for (int y = 0; y < gh; ++y)
    for (int x = 0; x < gw; ++x) {
      const size_t p = size_t(y) * gw + x;
      int best = 0;
      for (int c = 1; c < 25; ++c)
        if (o[c * plane + p] > o[best * plane + p]) best = c;
      const cv::Vec2f got = whole.uv.at<cv::Vec2f>(1 + 2 * y, 2 * x);
      const float u = best == 0 ? 0 : std::clamp(o[25 * plane + p], 0.0f, 1.0f);
      wrong += whole.part.at<uint8_t>(1 + 2 * y, 2 * x) != best || got[0] != u;
    }
  CHECK(wrong == 0);

  // Tiles of 6 x 6 output pixels (with G's halo) against the whole sub-grids.
  const UvMap tiled = generateIuv(pool, g, raw, {every, 36});
  double worst = 0;
  size_t partsDiffer = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      partsDiffer += tiled.part.at<uint8_t>(y, x) != whole.part.at<uint8_t>(y, x);
      const cv::Vec2f a = tiled.uv.at<cv::Vec2f>(y, x), b = whole.uv.at<cv::Vec2f>(y, x);
      worst = std::max({worst, double(std::abs(a[0] - b[0])), double(std::abs(a[1] - b[1]))});
    }
  INFO("tiled vs whole: worst U, V difference " << worst << ", parts differing " << partsDiffer);
  CHECK(worst <= 1e-5);
  CHECK(partsDiffer == 0);
}

TEST_CASE("inference: with the person's mask, each pixel in it gets a body part and none outside", "[nn]") {
  TensorPool pool(testDevice());
  Generator g(pool, smallGenerator(8, 1), 5);
  const int w = 40, h = 24;
  const UvMap raw = noiseIuv(w, h, 7);
  cv::Mat mask(h, w, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(0, 0, w / 2, h)).setTo(255);
  const UvMap free = generateIuv(pool, g, raw, {1, 1 << 20}), bounded = generateIuv(pool, g, raw, {1, 1 << 20}, mask);
  size_t filled = 0, wrong = 0;  // filled: person pixels G alone left as background
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int part = bounded.part.at<uint8_t>(y, x), freePart = free.part.at<uint8_t>(y, x);
      const cv::Vec2f uv = bounded.uv.at<cv::Vec2f>(y, x);
      if (!mask.at<uint8_t>(y, x)) {
        wrong += part != 0 || uv != cv::Vec2f(0, 0);
      } else if (freePart != 0) {
        wrong += part != freePart || uv != free.uv.at<cv::Vec2f>(y, x);
      } else {
        ++filled;
        wrong += part < 1 || part > 24 || !(uv[0] >= 0 && uv[0] <= 1 && uv[1] >= 0 && uv[1] <= 1);
      }
    }
  INFO(filled << " person pixels filled");
  CHECK(filled > 0);
  CHECK(wrong == 0);
  CHECK_THROWS_WITH(generateIuv(pool, g, raw, {1, 1 << 20}, mask(cv::Rect(0, 0, 10, 10))), Catch::Contains("mask"));
}

TEST_CASE("inference: the receptive radius is where an input pixel stops reaching the output", "[nn]") {
  TensorPool pool(testDevice());
  GeneratorShape shape = smallGenerator(8, 2, 5);
  Generator g(pool, shape, 6);
  const int r = receptiveRadius(shape);  // 2 x (2 x 2 + 2) = 12
  CHECK(r == 12);
  const int w = 2 * r + 9, h = 5;
  UvMap raw(w, h);
  raw.part.setTo(3);
  raw.uv.setTo(cv::Scalar(0.5, 0.5));
  const UvMap before = generateIuv(pool, g, raw, {1, 1 << 20});
  raw.uv.at<cv::Vec2f>(2, 0) = {0.9f, 0.1f};  // one pixel at the left edge changed
  const UvMap after = generateIuv(pool, g, raw, {1, 1 << 20});
  auto changed = [&](int x) { return after.uv.at<cv::Vec2f>(2, x) != before.uv.at<cv::Vec2f>(2, x); };
  CHECK(changed(r));
  CHECK_FALSE(changed(r + 1));
}

}  // namespace tuv::test
