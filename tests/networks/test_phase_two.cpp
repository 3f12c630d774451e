// Phase 2 of training (host/networks/phase_two.hpp): D_img learns while G stays as it is; the
// fake triplet is T_o rendered through G's parts and U, V, zero where the real frames are black;
// D_img's loss falls; a batch without the frames' colours is refused.
#include <catch2/catch.hpp>

#include "host/core/errors.hpp"
#include "host/networks/phase_two.hpp"
#include "tests/helpers.hpp"
#include "tests/networks/checks.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
constexpr int kTriplets = 2, kItems = 3 * kTriplets, kSize = 16;

// Random raw IUV in; frames of a flat colour with a little noise (the random texture's render
// looks different), black in the top-left quarter of every frame but in that quarter's first
// column, where the green of each triplet's last frame alone is not black.
TripletBatch batchWithFrames(TensorPool& pool) {
  const int plane = kSize * kSize;
  const RawIuv raw = randomRawIuv(kItems, kSize, 31, 1);  // no background: every pixel renders
  std::vector<float> image = randomFloats(size_t(kItems) * 3 * plane, 32, 0.65f, 0.75f);
  for (int m = 0; m < kItems; ++m)  // item m: frame m / kTriplets of triplet m % kTriplets
    for (int c = 0; c < 3; ++c)
      for (int y = 0; y < kSize / 2; ++y)
        for (int x = 0; x < kSize / 2; ++x)
          if (x > 0 || m / kTriplets != 2 || c != 1) image[(size_t(m) * 3 + c) * plane + y * kSize + x] = 0;
  TripletBatch b;
  b.input = rawInput(pool, raw.parts, raw.uv, kItems, kSize, kSize);
  b.image = Tensor(pool, {kItems, 3, kSize, kSize});
  b.image.upload(image);
  return b;
}

// The fake triplet of image.render() from G's output `out`: the render x 255, masked by the real
// triplets of `batch` as maskByRealReference masks it.
void checkFakeTriplet(TensorPool& pool, Tensor& out, const TripletBatch& batch, const Tensor& texture,
                      const AtlasLayout& atlas, ImageTerms& image) {
  Tensor logits(pool, {kItems, 25, kSize, kSize}), uv(pool, {kItems, 2, kSize, kSize});
  Tensor parts(pool, {kItems, 1, kSize, kSize}), rendered(pool, {kItems, 3, kSize, kSize});
  Channels(pool.device()).split(out, {&logits, &uv});
  SmoothnessMask(pool.device()).partsFromLogits(logits, parts);
  Render(pool, atlas).forward(uv, parts, texture, rendered);
  const std::vector<float> render = rendered.download(), frames = const_cast<Tensor&>(batch.image).download();
  const int plane = kSize * kSize;
  std::vector<double> real(size_t(kTriplets) * 9 * plane), want(real.size());
  for (int b = 0; b < kTriplets; ++b)  // items (frame, triplet) side by side: triplet x 9 channels
    for (int t = 0; t < 3; ++t)
      for (int c = 0; c < 3; ++c)
        for (int p = 0; p < plane; ++p) {
          const size_t item = ((size_t(t) * kTriplets + b) * 3 + c) * plane + p,
                       triplet = ((size_t(b) * 9) + t * 3 + c) * plane + p;
          real[triplet] = 255.0 * frames[item];
          want[triplet] = 255.0f * render[item];
        }
  maskByRealReference(real, 9, plane, want);
  const std::vector<float> fake = const_cast<Tensor&>(image.rendered()).download();
  for (size_t i = 0; i < fake.size(); ++i) {
    INFO("triplet " << i / (9 * plane) << " channel " << i / plane % 9 << " pixel " << i % plane);
    REQUIRE(fake[i] == float(want[i]));
  }
  // The reference: black everywhere in the triplet is masked, black in 8 of its 9 channels is not.
  const int blackPixel = 1, greenInOneFrame = kSize;  // (0, 1) and (1, 0)
  for (int c = 0; c < 9; ++c) {
    CHECK(want[size_t(c) * plane + blackPixel] == 0);
    CHECK(want[size_t(c) * plane + greenInOneFrame] ==
          float(255.0f * render[size_t(c / 3 * kTriplets * 3 + c % 3) * plane + greenInOneFrame]));
  }
}

}  // namespace

TEST_CASE("phase two: D_img learns from T_o rendered through G, masked by the real frames, and G stays", "[nn]") {
  TensorPool pool(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(8);
  Tensor texture(pool, {3, atlas.height(), atlas.width()});
  texture.upload(randomFloats(texture.count(), 33, 0, 1));
  Generator g(pool, smallGenerator(8, 1), 3);
  Discriminator d(pool, smallDiscriminator(9), 4);
  const std::vector<std::vector<float>> gBefore = weightsOf(g), dBefore = weightsOf(d);
  AdamOptions options;
  options.rate = 1e-3;
  ImageTerms image(pool, d, texture, atlas, options);
  PhaseTwo phase(pool, g, image);
  const TripletBatch batch = batchWithFrames(pool);
  phase.step(batch);
  const float first = const_cast<Tensor&>(image.discriminatorLoss()).download()[0];
  CHECK(weightsOf(g) == gBefore);
  CHECK(weightsOf(d) != dBefore);

  Tensor out(pool, batch.input.shape());
  g.forward(batch.input, out);
  checkFakeTriplet(pool, out, batch, texture, atlas, image);

  for (int step = 2; step <= 40; ++step) phase.step(batch);
  const float last = const_cast<Tensor&>(image.discriminatorLoss()).download()[0];
  INFO("D_img loss " << first << " -> " << last);
  // Slowly: batch norm on the real and the fake batch apart (as the official) hides their means.
  CHECK(last < 0.9 * first);
}

// The mask alone, on any G output (no network runs): small enough for the Oclgrind pass.
TEST_CASE("phase two: the fake triplet is the render of any G output, zero where the real frames are black", "[nn]") {
  TensorPool pool(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(8);
  Tensor texture(pool, {3, atlas.height(), atlas.width()});
  texture.upload(randomFloats(texture.count(), 34, 0, 1));
  Discriminator d(pool, smallDiscriminator(9), 5);
  ImageTerms image(pool, d, texture, atlas, {});
  const TripletBatch batch = batchWithFrames(pool);
  Tensor out(pool, batch.input.shape());
  out.upload(randomFloats(out.count(), 35, -2, 2));
  image.render(batch, out);
  checkFakeTriplet(pool, out, batch, texture, atlas, image);
}

TEST_CASE("phase two: a batch without the frames' colours is refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  const AtlasLayout atlas = AtlasLayout::densePose(8);
  Tensor texture(pool, {3, atlas.height(), atlas.width()});
  Generator g(pool, smallGenerator(8, 1), 1);
  Discriminator d(pool, smallDiscriminator(9), 2);
  ImageTerms image(pool, d, texture, atlas, {});
  PhaseTwo phase(pool, g, image);
  TripletBatch batch = batchWithFrames(pool);
  batch.image = Tensor();
  CHECK_THROWS_WITH(phase.step(batch), Catch::Contains("colours"));
  Discriminator wrong(pool, {6, 8, 2, 4}, 3);
  CHECK_THROWS_AS(ImageTerms(pool, wrong, texture, atlas, {}), Error);
}

}  // namespace tuv::test
