// Phase 3 of training (host/networks/phase_three.hpp) and the image terms' gradient
// (host/networks/phase_two.hpp, ImageTerms): dUv against the central difference of their loss;
// the official schedule; without the image weights a step moves G as phase 1's alone, with them
// the second Adam moves exactly the weights whose image gradient is over the floor; same bits
// from the same seeds.
#include <catch2/catch.hpp>

#include <cmath>

#include "host/networks/phase_three.hpp"
#include "tests/helpers.hpp"
#include "tests/networks/checks.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
constexpr int kTriplets = 2, kItems = 3 * kTriplets, kSize = 16, kTile = 8;

// Raw IUV at random (no background); the target moves U, V by a smooth field; frames of a
// flat colour with noise, black in the top-left quarter.
TripletBatch fullBatch(TensorPool& pool) {
  const int plane = kSize * kSize;
  const RawIuv raw = randomRawIuv(kItems, kSize, 41, 1);
  std::vector<float> target(kItems * 2 * plane), real(kItems * 3 * plane);
  std::vector<float> image = randomFloats(size_t(kItems) * 3 * plane, 42, 0.3f, 0.8f);
  for (int m = 0; m < kItems; ++m)
    for (int p = 0; p < plane; ++p) {
      for (int c = 0; c < 2; ++c) {
        const size_t at = (size_t(m) * 2 + c) * plane + p;
        target[at] = raw.uv[at] + 0.05f * std::sin(0.5f * (p % kSize) + c + m);
        real[(size_t(m) * 3 + 1 + c) * plane + p] = target[at];
      }
      real[size_t(m) * 3 * plane + p] = raw.parts[m * plane + p];
      if (p / kSize < kSize / 2 && p % kSize < kSize / 2)
        for (int c = 0; c < 3; ++c) image[(size_t(m) * 3 + c) * plane + p] = 0;
    }
  auto upload = [&](int channels, const std::vector<float>& v) {
    Tensor t(pool, {kItems, channels, kSize, kSize});
    t.upload(v);
    return t;
  };
  TripletBatch b;
  b.input = rawInput(pool, raw.parts, raw.uv, kItems, kSize, kSize);
  b.parts = upload(1, raw.parts);
  b.uv = upload(2, target);
  b.real = upload(3, real);
  b.image = upload(3, image);
  return b;
}

struct Networks {
  Generator g;
  Discriminator spatial, temporal, image;
  Networks(TensorPool& pool, uint64_t seed)
      : g(pool, smallGenerator(16, 1), seed),
        spatial(pool, smallDiscriminator(2), seed + 100),
        temporal(pool, smallDiscriminator(6), seed + 200),
        image(pool, smallDiscriminator(9), seed + 300) {}
};

// A smooth pattern: the render is then smooth in U, V between the texel lines, where a random
// texture's kinks would need central-difference steps under 1e-4.
struct Texture {
  AtlasLayout atlas = AtlasLayout::densePose(kTile);
  Tensor t;
  explicit Texture(TensorPool& pool) : t(pool, {3, atlas.height(), atlas.width()}) {
    std::vector<float> v(t.count());
    for (size_t i = 0; i < v.size(); ++i) {
      const size_t c = i / (size_t(atlas.height()) * atlas.width()), x = i % atlas.width(), y = i / atlas.width();
      v[i] = 0.5f + 0.4f * std::sin(0.35f * x + 0.25f * y + 2.0f * c);
    }
    t.upload(v);
  }
};

}  // namespace

TEST_CASE("phase three: the official schedule", "[nn]") {
  CHECK(scheduleFactor(Term::L2, 3, 1) == Approx(0.8));
  CHECK(scheduleFactor(Term::ImageGan, 3, 1) == Approx(0.8));
  CHECK(scheduleFactor(Term::TemporalGan, 3, 1) == Approx(0.8));
  CHECK(scheduleFactor(Term::Smoothness, 3, 1) == 0);  // the official factor_uv_gradient starts at 0.0
  CHECK(LossSchedule::official(3, 1)[Term::SpatialGan] == Approx(30 * 0.8));  // the UV adversaries x30
  CHECK(scheduleFactor(Term::L2, 3, 2000) == Approx(0.792));
  CHECK(scheduleFactor(Term::ImageL2, 3, 2000) == Approx(0.88));
  CHECK(scheduleFactor(Term::ImageGan, 3, 6000) == 1);  // 0.8 x 1.1^3 capped
}

TEST_CASE("phase three: the image terms' gradient in U, V equals the central difference of their loss", "[nn]") {
  TensorPool pool(testDevice());
  Texture texture(pool);
  Discriminator d(pool, smallDiscriminator(9), 7);
  ImageTerms image(pool, d, texture.t, texture.atlas, {});
  const TripletBatch batch = fullBatch(pool);
  const size_t plane = size_t(kSize) * kSize;
  const std::vector<float> logits = randomFloats(kItems * 25 * plane, 44, -2, 2);
  const std::vector<float> uv = randomFloats(kItems * 2 * plane, 45, 0.1f, 0.9f);
  LossSchedule schedule = LossSchedule::official(3, 1);
  schedule[Term::ImageGan] = official_loss::kImageGan;
  schedule[Term::ImageL2] = official_loss::kImageL2;
  Tensor dUv(pool, {kItems, 2, kSize, kSize});
  // The loss G sees: 1e-2 x the image L2 terms + 10 x D_img's adversarial term.
  auto loss = [&](const Tensors& x) {
    Tensor l(pool, {kItems, 25, kSize, kSize}), u(pool, {kItems, 2, kSize, kSize}), out(pool, batch.input.shape());
    l.upload(logits);
    std::vector<float> v(x[0].begin(), x[0].end());
    u.upload(v);
    Channels(pool.device()).concat({&l, &u}, out);
    image.render(batch, out);
    image.generatorGradient(schedule, dUv);
    return 1e-2 * valueOf(image.imageL2()) + 10 * valueOf(image.ganImage());
  };
  loss({toDouble(uv)});
  const std::vector<float> analytic = dUv.download();
  const Directional d1 = directionalCheck(loss, {toDouble(uv)}, {toDouble(analytic)}, 46, 1e-3);
  INFO("directional derivative: analytic " << d1.analytic << ", central difference " << d1.numeric);
  CHECK(std::abs(d1.analytic) > 1e-3);
  CHECK(d1.numeric == Approx(d1.analytic).epsilon(0.02));
}

TEST_CASE("phase three: the image Adam moves exactly the weights whose image gradient is over the floor", "[nn]") {
  // The official floor, 1e2, is above every image gradient of this small net (the largest: 7.8).
  constexpr double kFloor = 0.5;
  TensorPool pool(testDevice());
  Texture texture(pool);
  const TripletBatch batch = fullBatch(pool);
  LossSchedule schedule = LossSchedule::official(3, 1);

  // Phase 1's calls alone: G after generatorStep, then D_t.
  Networks plain(pool, 9);
  PhaseOne onePlain(pool, plain.g, plain.spatial, plain.temporal, testAdam(), Variant::V3);
  onePlain.generatorStep(batch, schedule);
  // The image gradient at that G, by hand.
  ImageTerms byHand(pool, plain.image, texture.t, texture.atlas, testAdam());
  Tensor out(pool, batch.input.shape()), dUv(pool, {kItems, 2, kSize, kSize}), dOut(pool, batch.input.shape());
  Tensor dLogits(pool, {kItems, 25, kSize, kSize});
  plain.g.forward(batch.input, out);
  byHand.render(batch, out);
  byHand.generatorGradient(schedule, dUv);
  dLogits.fill(0);
  Channels(pool.device()).concat({&dLogits, &dUv}, dOut);
  plain.g.backward(dOut, nullptr);
  const std::vector<float> gradient = flatGradients(plain.g);
  onePlain.temporalStep(batch);
  const std::vector<float> gPlain = flatWeights(plain.g);

  Networks full(pool, 9);
  PhaseOne one(pool, full.g, full.spatial, full.temporal, testAdam(), Variant::V3);
  ImageTerms image(pool, full.image, texture.t, texture.atlas, testAdam());
  PhaseThree phase(pool, full.g, one, image, testAdam(), kFloor);
  phase.step(batch, schedule);
  const std::vector<float> gFull = flatWeights(full.g);
  REQUIRE(gFull.size() == gradient.size());
  size_t large = 0, moved = 0, movedLarge = 0;

  for (size_t i = 0; i < gradient.size(); ++i) {
    const bool isLarge = std::abs(gradient[i]) >= kFloor, differs = gFull[i] != gPlain[i];
    large += isLarge;
    moved += differs;
    movedLarge += isLarge && differs;
  }
  INFO(gradient.size() << " weights: image gradient >= " << kFloor << " at " << large << ", moved by the image Adam "
                       << moved);
  CHECK(large > 0);
  CHECK(large < gradient.size());  // the floor drops some
  CHECK(moved == large);
  CHECK(movedLarge == large);
  CHECK(phase.keptFraction() == Approx(double(large) / gradient.size()));
  CHECK(valueOf(image.discriminatorLoss()) > 0);

  // Without the image weights nothing is left for the image Adam: G moves as phase 1's alone.
  Networks zero(pool, 9);
  PhaseOne oneZero(pool, zero.g, zero.spatial, zero.temporal, testAdam(), Variant::V3);
  ImageTerms imageZero(pool, zero.image, texture.t, texture.atlas, testAdam());
  PhaseThree phaseZero(pool, zero.g, oneZero, imageZero, testAdam(), kFloor);
  schedule[Term::ImageGan] = schedule[Term::ImageL2] = 0;
  phaseZero.step(batch, schedule);
  CHECK(flatWeights(zero.g) == gPlain);
}

TEST_CASE("phase three: the same seeds give the same bits", "[nn]") {
  TensorPool pool(testDevice());
  Texture texture(pool);
  const TripletBatch batch = fullBatch(pool);
  std::vector<float> runs[2];
  for (auto& run : runs) {
    Networks n(pool, 11);
    PhaseOne one(pool, n.g, n.spatial, n.temporal, testAdam(), Variant::V3);
    ImageTerms image(pool, n.image, texture.t, texture.atlas, testAdam());
    PhaseThree phase(pool, n.g, one, image, testAdam());
    for (int step = 1; step <= 2; ++step) phase.step(batch, LossSchedule::official(3, step));
    run = flatWeights(n.g);
    for (float w : flatWeights(n.image)) run.push_back(w);
  }
  CHECK(runs[0] == runs[1]);
}

}  // namespace tuv::test
