// Phase 1 of training (host/networks/phase_one.hpp): the official schedule, the same bits from
// the same seeds, progress of the supervised terms with the adversaries on, V1 leaving D_t alone,
// refusals.
#include <catch2/catch.hpp>

#include <cmath>

#include "host/core/errors.hpp"
#include "host/networks/phase_one.hpp"
#include "tests/helpers.hpp"
#include "tests/networks/checks.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
constexpr int kTriplets = 2, kItems = 3 * kTriplets, kSize = 16;

// Raw parts and U, V at random; the target keeps the parts and moves U, V by a smooth field;
// the "real" triplets are the target itself (enough for the mechanics).
TripletBatch syntheticBatch(TensorPool& pool) {
  const int plane = kSize * kSize;
  const RawIuv raw = randomRawIuv(kItems, kSize, 21, 0);
  const std::vector<float>&parts = raw.parts, &uv = raw.uv;
  std::vector<float> target(kItems * 2 * plane), real(kItems * 3 * plane);
  for (int m = 0; m < kItems; ++m)
    for (int c = 0; c < 2; ++c)
      for (int p = 0; p < plane; ++p) {
        const size_t at = (size_t(m) * 2 + c) * plane + p;
        target[at] = uv[at] + 0.05f * std::sin(0.5f * (p % kSize) + c + m);
        real[(size_t(m) * 3 + 1 + c) * plane + p] = target[at];
        real[size_t(m) * 3 * plane + p] = parts[m * plane + p];
      }
  const std::vector<int64_t> shape1{kItems, 1, kSize, kSize}, shape2{kItems, 2, kSize, kSize};
  TripletBatch b;
  b.input = rawInput(pool, parts, uv, kItems, kSize, kSize);
  b.parts = Tensor(pool, shape1);
  b.parts.upload(parts);
  b.uv = Tensor(pool, shape2);
  b.uv.upload(target);
  b.real = Tensor(pool, {kItems, 3, kSize, kSize});
  b.real.upload(real);
  return b;
}

struct Networks {
  Generator g;
  Discriminator spatial, temporal;
  Networks(TensorPool& pool, uint64_t seed)
      : g(pool, smallGenerator(), seed),
        spatial(pool, smallDiscriminator(2), seed + 100),
        temporal(pool, smallDiscriminator(6), seed + 200) {}
  static GeneratorShape smallGenerator() {
    GeneratorShape s;
    s.channels = 32;
    s.blocks = 1;
    s.kernel = 3;
    return s;
  }
  static DiscriminatorShape smallDiscriminator(int channels) {
    DiscriminatorShape s;
    s.inputChannels = channels;
    s.channels = 8;
    s.blocks = 2;
    return s;
  }
};

}  // namespace

TEST_CASE("phase one: the official loss schedule", "[nn]") {
  CHECK(scheduleFactor(Term::L2, 1, 1) == 1);
  CHECK(scheduleFactor(Term::TemporalGan, 1, 1) == Approx(0.1));
  CHECK(scheduleFactor(Term::L2, 1, 2000) == Approx(0.99));
  CHECK(scheduleFactor(Term::Smoothness, 1, 2000) == Approx(0.11));
  CHECK(scheduleFactor(Term::L2, 1, 3999) == Approx(0.99));
  CHECK(scheduleFactor(Term::TemporalGan, 1, 50000) == 1);    // 0.1 x 1.1^25 capped
  CHECK(scheduleFactor(Term::L2, 1, 240000) == 0.3);          // 0.99^120 = 0.299, floored
  CHECK(scheduleFactor(Term::CrossEntropy, 1, 240000) == 1);  // not scheduled
  ScheduleRates r;
  r.floor = 0.5;
  r.ceiling = 0.2;
  CHECK(scheduleFactor(Term::L2, 1, 240000, r) == 0.5);
  CHECK(scheduleFactor(Term::TemporalGan, 1, 240000, r) == 0.2);
  CHECK(scheduleFactor(Term::Smoothness, 1, 2000, r) == Approx(0.11));  // under the ceiling yet
  CHECK(scheduleFactor(Term::L2, 3, 240000, r) == 0.5);
  CHECK(scheduleFactor(Term::ImageGan, 3, 1, r) == 0.2);  // 0.8 from the start, capped
  // The weights: the official's times the factor; the terms not in the official at 0.
  namespace ol = official_loss;
  const LossSchedule first = LossSchedule::official(1, 1), third = LossSchedule::official(3, 1);
  CHECK(first[Term::L2] == ol::kUvL2);
  CHECK(first[Term::Gradient] == ol::kUvGradient * ol::kUvL2);
  CHECK(first[Term::SpatialGan] == ol::kGan);
  CHECK(first[Term::TemporalGan] == Approx(ol::kGan * 0.1));
  CHECK(first[Term::Smoothness] == Approx(ol::kUvL2 * 0.1));
  CHECK((first[Term::ImageL2] == 0 && first[Term::ImageGan] == 0));  // phase 3's
  CHECK((first[Term::TemporalL2] == 0 && first[Term::CrossEntropyOfChange] == 0));
  CHECK(third[Term::SpatialGan] == Approx(30 * 0.8));
  CHECK(third[Term::Smoothness] == 0);  // the official's phase 3 has none
  CHECK(third[Term::ImageL2] == Approx(ol::kImageL2 * 0.8));
}

TEST_CASE("phase one: the same seeds give the same bits", "[nn]") {
  TensorPool pool(testDevice());
  const TripletBatch batch = syntheticBatch(pool);
  std::vector<std::vector<float>> runs[2];
  for (auto& run : runs) {
    Networks n(pool, 5);
    PhaseOne phase(pool, n.g, n.spatial, n.temporal, testAdam(), Variant::V2);
    for (int step = 1; step <= 3; ++step) phase.step(batch, LossSchedule::official(1, step));
    run = weightsOf(n.g);
    for (auto& w : weightsOf(n.temporal)) run.push_back(w);
  }
  CHECK(runs[0] == runs[1]);
}

TEST_CASE("phase one: the supervised terms fall with both adversaries on, and V1 leaves D_t alone", "[nn]") {
  TensorPool pool(testDevice());
  const TripletBatch batch = syntheticBatch(pool);
  for (Variant variant : {Variant::V1, Variant::V2}) {
    INFO("variant V" << (variant == Variant::V1 ? 1 : 2));
    Networks n(pool, 7);
    const std::vector<std::vector<float>> temporalBefore = weightsOf(n.temporal);
    PhaseOne phase(pool, n.g, n.spatial, n.temporal, testAdam(), variant);
    double firstL2 = 0, firstCe = 0;
    for (int step = 1; step <= 60; ++step) {
      phase.step(batch, LossSchedule::official(1, step));
      if (step == 1) firstL2 = valueOf(phase.losses().l2), firstCe = valueOf(phase.losses().crossEntropy);
    }
    const PhaseOneLosses& l = phase.losses();
    const double l2 = valueOf(l.l2), ce = valueOf(l.crossEntropy);
    INFO("L2 " << firstL2 << " -> " << l2 << ", CE " << firstCe << " -> " << ce << ", D_s " << valueOf(l.discSpatial)
               << ", G vs D_s " << valueOf(l.ganSpatial));
    // With the official weights the U, V terms (x 255^2) dominate the first steps: L2 falls fast,
    // the parts' cross-entropy slowly.
    CHECK(l2 <= firstL2 / 10);
    CHECK(ce <= 0.9 * firstCe);
    CHECK(std::isfinite(valueOf(l.discSpatial)));
    if (variant == Variant::V1) {
      CHECK(weightsOf(n.temporal) == temporalBefore);
    } else {
      INFO("D_t " << valueOf(l.discTemporal) << ", smoothness " << valueOf(l.spatialSmoothness) << " "
                  << valueOf(l.temporalSmoothness) << " " << valueOf(l.secondOrderSmoothness));
      CHECK(weightsOf(n.temporal) != temporalBefore);
      CHECK(std::isfinite(valueOf(l.discTemporal)));
    }
  }
}

TEST_CASE("phase one: each adversary alone moves G's U, V outputs", "[nn]") {
  // With the L2 and gradient terms off, only an adversary reaches the output layer's U, V rows
  // (the parts' cross-entropy reaches only the other 25): they move exactly when it is on.
  TensorPool pool(testDevice());
  const TripletBatch batch = syntheticBatch(pool);
  struct Case {
    Variant variant;
    double uv, temporal;
    bool moves;
  };
  for (const Case& c : {Case{Variant::V1, 0, 0, false}, Case{Variant::V1, 1, 0, true}, Case{Variant::V2, 0, 0, false},
                        Case{Variant::V2, 0, 1, true}}) {
    INFO("D_s weight " << c.uv << ", D_t weight " << c.temporal);
    Networks n(pool, 11);
    Tensor* out = nullptr;
    for (const auto& [name, t] : n.g.namedParameters())
      if (name == "output.weight") out = t;
    REQUIRE(out);
    const std::vector<float> before = out->download();
    PhaseOne phase(pool, n.g, n.spatial, n.temporal, testAdam(), c.variant);
    LossSchedule schedule;  // every weight 0 but these
    schedule[Term::CrossEntropy] = 1;
    schedule[Term::SpatialGan] = official_loss::kGan * c.uv;
    schedule[Term::TemporalGan] = official_loss::kGan * c.temporal;
    phase.step(batch, schedule);
    const std::vector<float> after = out->download();
    const size_t uvRows = before.size() / 27 * 25;  // rows 25 and 26 of 27
    const bool moved = !std::equal(before.begin() + uvRows, before.end(), after.begin() + uvRows);
    CHECK(moved == c.moves);
    CHECK(!std::equal(before.begin(), before.begin() + uvRows, after.begin()));  // the parts' rows: CE
  }
}

TEST_CASE("phase one: the U, V L2 counts the target's body parts only, every pixel with the official's", "[nn]") {
  TensorPool pool(testDevice());
  TripletBatch batch = syntheticBatch(pool);
  // The same batch but for the target's U, V where its part is background (about 1 pixel in 25).
  TripletBatch moved = syntheticBatch(pool);
  const std::vector<float> parts = batch.parts.download();
  std::vector<float> uv = batch.uv.download();
  const size_t plane = size_t(kSize) * kSize;
  int background = 0;
  for (size_t i = 0; i < parts.size(); ++i)
    if (parts[i] == 0) {
      ++background;
      for (int c = 0; c < 2; ++c) uv[(i / plane * 2 + c) * plane + i % plane] += 0.5f;
    }
  REQUIRE(background > 0);
  moved.uv.upload(uv);
  // The gradient loss and D_s off: G's gradients see the target's U, V through the L2 alone.
  LossSchedule schedule = LossSchedule::official(1, 1);
  schedule[Term::Gradient] = schedule[Term::SpatialGan] = schedule[Term::TemporalGan] = 0;
  for (bool foregroundOnly : {true, false}) {
    INFO((foregroundOnly ? "body parts only" : "every pixel"));
    std::vector<float> gradients[2], l2[2];
    const TripletBatch* batches[] = {&batch, &moved};
    for (int k = 0; k < 2; ++k) {
      Networks n(pool, 5);
      PhaseOne phase(pool, n.g, n.spatial, n.temporal, testAdam(), Variant::V1, foregroundOnly);
      phase.generatorGradients(*batches[k], schedule);
      gradients[k] = flatGradients(n.g);
      l2[k] = const_cast<Tensor&>(phase.losses().l2).download();
    }
    CHECK((gradients[0] == gradients[1]) == foregroundOnly);
    CHECK((l2[0] == l2[1]) == foregroundOnly);
  }
}

TEST_CASE("phase one: the temporal L2 compares G's change from frame to frame with the target's or its base's",
          "[nn]") {
  TensorPool pool(testDevice());
  const int64_t plane = int64_t(kSize) * kSize, frame = int64_t(kTriplets) * 2 * plane;
  LossSchedule schedule = LossSchedule::official(1, 1);
  schedule[Term::TemporalL2] = 3 * schedule[Term::L2];
  // G's base is its input's U, V; where the raw IUV covers a pixel in both frames the residual
  // term compares with it too, besides the target (whose parts cover every pixel here, so that
  // pixels the raw IUV covers in one frame or none count).
  const RawIuv raw = randomRawIuv(kItems, kSize, 21, 0);
  for (const auto& [foregroundOnly, ofResidual] : {std::pair{true, false}, {false, false}, {true, true}}) {
    INFO((foregroundOnly ? "body parts only" : "every pixel") << (ofResidual ? ", of the residual" : ""));
    schedule.temporalL2OfResidual = ofResidual;
    TripletBatch batch = syntheticBatch(pool);
    if (ofResidual) batch.parts.fill(1);
    Networks n(pool, 9);
    Tensor out(pool, {kItems, 27, kSize, kSize}), logits(pool, {kItems, 25, kSize, kSize}),
        uvTensor(pool, {kItems, 2, kSize, kSize});
    n.g.forward(batch.input, out);
    Channels(pool.device()).split(out, {&logits, &uvTensor});
    const std::vector<float> uv = uvTensor.download(), parts = batch.parts.download(), target = batch.uv.download();
    // sum over t of m_t m_t+1 ((u_t+1 - u_t) - (p_t+1 - p_t))^2 over one frame's elements
    double expected = 0;
    int covered = 0, uncovered = 0;
    for (int t = 0; t < 2; ++t)
      for (int64_t e = 0; e < frame; ++e) {
        const int64_t item = e / (2 * plane), pixel = item * plane + e % plane;
        const int64_t a = t * frame + e, b = a + frame, pa = t * kTriplets * plane + pixel, pb = pa + kTriplets * plane;
        const double m = !foregroundOnly ? 1.0 : (parts[pa] > 0) * (parts[pb] > 0);
        const bool both = raw.parts[pa] > 0 && raw.parts[pb] > 0;
        covered += ofResidual && both, uncovered += ofResidual && !both;
        const double d = (double(uv[b]) - uv[a]) - (double(target[b]) - target[a]);
        const double dBase = (double(uv[b]) - uv[a]) - (double(raw.uv[b]) - raw.uv[a]);
        expected += m * d * d + (ofResidual && both ? m * dBase * dBase : 0.0);
      }
    expected /= frame;
    CHECK((!ofResidual || (covered > 0 && uncovered > 0)));
    PhaseOne phase(pool, n.g, n.spatial, n.temporal, testAdam(), Variant::V1, foregroundOnly);
    phase.generatorGradients(batch, schedule);
    CHECK(valueOf(phase.losses().temporalL2) == Approx(expected).epsilon(1e-4));
    const std::vector<float> with = flatGradients(n.g);
    LossSchedule off = schedule;
    off[Term::TemporalL2] = 0;
    phase.generatorGradients(batch, off);
    CHECK(flatGradients(n.g) != with);  // the term reaches G
  }
}

TEST_CASE(
    "phase one: --lambda-ce-change weighs the cross-entropy up where the raw IUV and the target disagree "
    "on the person",
    "[nn]") {
  TensorPool pool(testDevice());
  const int64_t plane = int64_t(kSize) * kSize, b = kTriplets;
  TripletBatch batch = syntheticBatch(pool);
  // Every 7th pixel of the target's parts: person where the raw IUV has none, background where it has one.
  std::vector<float> parts = batch.parts.download();
  const std::vector<float> rawParts = parts;
  for (size_t i = 0; i < parts.size(); i += 7) parts[i] = parts[i] > 0 ? 0.0f : 3.0f;
  batch.parts.upload(parts);
  Networks n(pool, 11);
  Tensor out(pool, {kItems, 27, kSize, kSize}), logits(pool, {kItems, 25, kSize, kSize}),
      uv(pool, {kItems, 2, kSize, kSize});
  n.g.forward(batch.input, out);
  Channels(pool.device()).split(out, {&logits, &uv});
  const std::vector<float> all = logits.download();
  RefTensor logits0{{b, 25, kSize, kSize}, std::vector<double>(all.begin(), all.begin() + b * 25 * plane)};
  RefTensor target0{{b, 1, kSize, kSize}, std::vector<double>(parts.begin(), parts.begin() + b * plane)};
  RefTensor weight{target0.shape, std::vector<double>(b * plane, 1.0)};
  const double extra = 4;
  int changed = 0;
  for (int64_t p = 0; p < b * plane; ++p)
    if ((rawParts[p] > 0) != (parts[p] > 0)) weight.data[p] += extra, ++changed;
  REQUIRE(changed > 0);
  LossSchedule schedule = LossSchedule::official(1, 1);
  PhaseOne phase(pool, n.g, n.spatial, n.temporal, testAdam(), Variant::V1);
  phase.generatorGradients(batch, schedule);
  CHECK(valueOf(phase.losses().crossEntropy) == Approx(crossEntropyReference(logits0, target0, nullptr)).epsilon(1e-5));
  const std::vector<float> plain = flatGradients(n.g);
  schedule[Term::CrossEntropyOfChange] = extra;
  phase.generatorGradients(batch, schedule);
  CHECK(valueOf(phase.losses().crossEntropy) ==
        Approx(crossEntropyReference(logits0, target0, nullptr, &weight)).epsilon(1e-5));
  CHECK(flatGradients(n.g) != plain);  // the weight reaches G
}

TEST_CASE("phase one: save -> load -> continue gives the same bits as never stopping", "[nn]") {
  TensorPool pool(testDevice());
  const TripletBatch batch = syntheticBatch(pool);
  const fs::path file = freshDir("phase_one_resume") / "step2.safetensors";
  Networks straight(pool, 13);
  PhaseOne once(pool, straight.g, straight.spatial, straight.temporal, testAdam(), Variant::V2);
  for (int step = 1; step <= 4; ++step) once.step(batch, LossSchedule::official(1, step));
  {
    Networks first(pool, 13);
    PhaseOne phase(pool, first.g, first.spatial, first.temporal, testAdam(), Variant::V2);
    for (int step = 1; step <= 2; ++step) phase.step(batch, LossSchedule::official(1, step));
    Checkpoint c;
    phase.save(c);
    writeCheckpoint(file, c);
  }
  Networks resumed(pool, 77);  // other initial weights
  PhaseOne phase(pool, resumed.g, resumed.spatial, resumed.temporal, testAdam(), Variant::V2);
  phase.load(readCheckpoint(file), file);
  CHECK(phase.steps() == 2);
  for (int step = 3; step <= 4; ++step) phase.step(batch, LossSchedule::official(1, step));
  CHECK(weightsOf(resumed.g) == weightsOf(straight.g));
  CHECK(weightsOf(resumed.spatial) == weightsOf(straight.spatial));
  CHECK(weightsOf(resumed.temporal) == weightsOf(straight.temporal));
  Checkpoint missing = readCheckpoint(file);
  missing.tensors.erase("dt.dense.bias");
  CHECK_THROWS_WITH(phase.load(missing, file), Catch::Contains("dt.dense.bias"));
}

TEST_CASE("phase one: a batch of no whole triplets and discriminators of other inputs are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Networks n(pool, 1);
  CHECK_THROWS_AS(PhaseOne(pool, n.g, n.temporal, n.spatial, testAdam(), Variant::V2), Error);
  PhaseOne phase(pool, n.g, n.spatial, n.temporal, testAdam(), Variant::V2);
  TripletBatch bad;
  bad.input = Tensor(pool, {4, 27, kSize, kSize});
  CHECK_THROWS_WITH(phase.step(bad, LossSchedule::official(1, 1)), Catch::Contains("whole triplets"));
}

}  // namespace tuv::test
