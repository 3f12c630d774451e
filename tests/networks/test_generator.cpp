// The generator (host/networks/generator.hpp): its size against the official formula, its output
// (logits, and tanh added to the input's U, V), its forward against the double reference, and
// its backward against directional central differences of that reference (weights and input).
#include <cmath>
#include <tuple>

#include <catch2/catch.hpp>

#include "host/core/errors.hpp"
#include "host/networks/generator.hpp"
#include "host/nn/adam.hpp"
#include "host/nn/loss.hpp"
#include "host/nn/onehot.hpp"
#include "tests/helpers.hpp"
#include "tests/networks/checks.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
GeneratorShape tinyShape() { return smallGenerator(4, 2); }

}  // namespace

TEST_CASE("generator: the paper preset has the official number of weights", "[nn]") {
  // tools/net.py's count: 7*7*27*128 + 128, 30 x 2 x (7*7*128*128 + 128), 7*7*128*27 + 27.
  CHECK(GeneratorShape::paper().parameterCount() == 48515483);
  TensorPool pool(testDevice());
  Generator g(pool, tinyShape(), 1);
  int64_t count = 0;
  for (Tensor* p : g.parameters()) count += static_cast<int64_t>(p->count());
  CHECK(count == tinyShape().parameterCount());
  CHECK(g.parameters().size() == g.gradients().size());
}

TEST_CASE("generator: with a zero output layer the logits are the part skip x the input's body parts, U, V the input's",
          "[nn]") {
  TensorPool pool(testDevice());
  GeneratorShape shape = tinyShape();
  shape.partSkip = GENERATE(0.0, 2.5);
  Generator g(pool, shape, 2);
  const std::vector<std::pair<std::string, Tensor*>> params = g.namedParameters();
  for (const auto& [name, t] : params)
    if (name.rfind("output.", 0) == 0) t->upload(std::vector<float>(t->count(), 0.0f));
  Tensor x(pool, {2, 27, 5, 6}), out(pool, {2, 27, 5, 6});
  const std::vector<float> xv = randomFloats(x.count(), 3, 0, 1);
  x.upload(xv);
  g.forward(x, out);
  const std::vector<float> ov = out.download();
  const size_t plane = 30;
  for (size_t n = 0; n < 2; ++n)
    for (size_t c = 0; c < 27; ++c)
      for (size_t p = 0; p < plane; ++p) {
        const size_t i = (n * 27 + c) * plane + p;
        INFO("part skip " << shape.partSkip << ", image " << n << " channel " << c << " pixel " << p);
        REQUIRE(ov[i] == (c == 0 ? 0.0f : c < 25 ? float(shape.partSkip) * xv[i] : xv[i]));
      }
}

TEST_CASE("generator: the SMPL-style input is U, V alone: 2 channels in, the 27 out, no part skip", "[nn]") {
  GeneratorShape shape = tinyShape();
  shape.partsIn = false;
  CHECK(shape.inputChannels() == 2);
  CHECK(shape.outputChannels() == 27);
  TensorPool pool(testDevice());
  Generator g(pool, shape, 1);
  Tensor iuv(pool, {1, 27, 4, 4}), out(pool, {1, 27, 4, 4});
  CHECK_THROWS_WITH(g.forward(iuv, out), Catch::Contains("has not 2 channels (U, V)"));
  shape.partSkip = 6;  // it adds the input's parts, which this input has not
  CHECK_THROWS_AS(Generator(pool, shape, 1), Error);
}

TEST_CASE("generator: zeroUvResidual keeps the part logits and makes U, V the input's", "[nn]") {
  TensorPool pool(testDevice());
  Generator g(pool, tinyShape(), 4);
  Tensor x(pool, {1, 27, 6, 7}), before(pool, {1, 27, 6, 7}), after(pool, {1, 27, 6, 7});
  const std::vector<float> xv = randomFloats(x.count(), 5, 0, 1);
  x.upload(xv);
  g.forward(x, before);
  g.zeroUvResidual();
  g.forward(x, after);
  const std::vector<float> b = before.download(), a = after.download();
  const size_t plane = 42;
  size_t uvMoved = 0;  // U, V that Xavier's weights had moved away from the input's
  for (size_t c = 0; c < 27; ++c)
    for (size_t p = 0; p < plane; ++p) {
      const size_t i = c * plane + p;
      INFO("channel " << c << " pixel " << p);
      if (c < 25) {
        REQUIRE(a[i] == b[i]);
      } else {
        REQUIRE(a[i] == xv[i]);
        uvMoved += b[i] != xv[i];
      }
    }
  CHECK(uvMoved > plane);
}

TEST_CASE("generator: device forward and backward against the double reference and its central differences", "[nn]") {
  TensorPool pool(testDevice());
  GeneratorShape shape = tinyShape();
  // The part skip with the parts in the input, the SMPL-style input (U, V alone), temporal
  // context (frames t-k..t+k in, the skips from frame t's channels), and U, V's skip from their
  // mean over the frames (--uv-base mean).
  std::tie(shape.partsIn, shape.partSkip, shape.context, shape.meanBase) =
      GENERATE(table<bool, double, int, bool>({{true, 0.0, 0, false},
                                               {true, 1.5, 0, false},
                                               {false, 0.0, 0, false},
                                               {true, 1.5, 1, false},
                                               {false, 0.0, 2, false},
                                               {true, 1.5, 2, true}}));
  INFO("parts in " << shape.partsIn << ", part skip " << shape.partSkip << ", context " << shape.context
                   << ", mean base " << shape.meanBase);
  Generator g(pool, shape, 4);
  const int n = 2, h = 6, w = 7;
  Tensor x(pool, {n, shape.inputChannels(), h, w});
  const std::vector<double> xv = toDouble(randomFloats(x.count(), 5));
  x.upload(std::vector<float>(xv.begin(), xv.end()));
  Tensor out(pool, {n, shape.outputChannels(), h, w}), dOut(pool, out.shape()), dIn(pool, x.shape());
  const std::vector<double> r = toDouble(randomFloats(out.count(), 6));  // dOut
  g.forward(x, out);
  dOut.upload(std::vector<float>(r.begin(), r.end()));
  g.backward(dOut, &dIn);

  std::vector<std::vector<double>> weights;
  for (Tensor* p : g.parameters()) weights.push_back(toDouble(p->download()));
  const double forwardError = worstNormRelative(out.download(), generatorReference(shape, weights, xv, n, h, w));
  INFO("forward: worst norm-relative error " << forwardError);
  CHECK(forwardError <= 1e-5);

  // L = sum(G(x) r) along a random direction of all the weights, and of the input, in double.
  // L = sum(out r) along a random direction of all the weights, and of the input.
  const std::vector<Tensor*> grads = g.gradients();
  Tensors weightGradients;
  for (Tensor* g : grads) weightGradients.push_back(toDouble(g->download()));
  const Directional dw =
      directionalCheck([&](const Tensors& moved) { return dot(generatorReference(shape, moved, xv, n, h, w), r); },
                       weights, weightGradients, 100);
  INFO("weights: device " << dw.analytic << ", central difference " << dw.numeric);
  CHECK(std::abs(dw.analytic - dw.numeric) <= 1e-4 * std::abs(dw.numeric));
  const Directional din = directionalCheck(
      [&](const Tensors& moved) { return dot(generatorReference(shape, weights, moved[0], n, h, w), r); }, {xv},
      {toDouble(dIn.download())}, 300);
  INFO("input: device " << din.analytic << ", central difference " << din.numeric);
  CHECK(std::abs(din.analytic - din.numeric) <= 1e-4 * std::abs(din.numeric));
}

TEST_CASE("generator: learns a part map and a UV correction (cross-entropy and L2 fall 10x)", "[nn]") {
  // Raw IUV in (random parts, random U, V); the target keeps the parts and moves U, V by a
  // smooth field: the supervised half of the paper's phase 1 (L2 on U, V and the parts' CE).
  TensorPool pool(testDevice());
  Generator g(pool, smallGenerator(32, 1), 9);
  const int n = 2, h = 12, w = 12, plane = h * w;
  std::vector<float> parts(n * plane), uv(n * 2 * plane), targetUv(n * 2 * plane);
  const std::vector<float> noise = randomFloats(n * plane * 3, 10, 0, 1);
  for (int i = 0; i < n * plane; ++i) parts[i] = std::floor(noise[i] * 25);
  for (int m = 0; m < n; ++m)
    for (int c = 0; c < 2; ++c)
      for (int p = 0; p < plane; ++p) {
        const size_t at = (m * 2 + c) * plane + p;
        uv[at] = noise[n * plane + at];
        targetUv[at] = uv[at] + 0.05f * std::sin(0.5f * (p % w) + c);
      }
  Tensor partIndex(pool, {n, 1, h, w}), uvTarget(pool, {n, 2, h, w});
  partIndex.upload(parts);
  uvTarget.upload(targetUv);
  const Tensor x = rawInput(pool, parts, uv, n, h, w);
  Channels channels(pool.device());

  AdamOptions options;
  options.rate = 3e-3;
  options.beta1 = 0.9;
  Adam adam(pool, options, g.parameters());
  SoftmaxCrossEntropy crossEntropy(pool);
  DistanceLoss l2(pool, Distance::L2);
  Tensor out(pool, x.shape()), logits(pool, {n, 25, h, w}), uvOut(pool, {n, 2, h, w});
  Tensor dLogits(pool, logits.shape()), dUv(pool, uvOut.shape()), dOut(pool, out.shape());
  double firstCe = 0, firstL2 = 0, ce = 0, l2Value = 0;
  for (int step = 0; step < 300; ++step) {
    g.forward(x, out);
    channels.split(out, {&logits, &uvOut});
    ce = crossEntropy.forward(logits, partIndex).download()[0];
    l2Value = l2.forward(uvOut, uvTarget).download()[0];
    if (step == 0) firstCe = ce, firstL2 = l2Value;
    if (ce <= firstCe / 10 && l2Value <= firstL2 / 10) break;
    crossEntropy.backward(logits, partIndex, 1, dLogits);
    l2.backward(uvOut, uvTarget, nullptr, 100, dUv);  // U, V errors are small: weighted up
    channels.concat({&dLogits, &dUv}, dOut);
    g.backward(dOut, nullptr);
    adam.step(g.gradients());
  }
  INFO("cross-entropy " << firstCe << " -> " << ce << ", L2 " << firstL2 << " -> " << l2Value << " after "
                        << adam.steps() << " steps");
  CHECK(ce <= firstCe / 10);
  CHECK(l2Value <= firstL2 / 10);
}

TEST_CASE("generator: inputs of another shape and a backward before any forward are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Generator g(pool, tinyShape(), 1);
  Tensor dOut(pool, {1, 27, 4, 4});
  CHECK_THROWS_WITH(g.backward(dOut, nullptr), Catch::Contains("before forward"));
  Tensor wrong(pool, {1, 26, 4, 4}), out(pool, {1, 27, 4, 4});
  CHECK_THROWS_WITH(g.forward(wrong, out), Catch::Contains("27 channels"));
  GeneratorShape even = tinyShape();
  even.kernel = 4;
  CHECK_THROWS_AS(Generator(pool, even, 1), Error);
  GeneratorShape negative = tinyShape();
  negative.partSkip = GENERATE(-1.0, std::nan(""));
  CHECK_THROWS_WITH(Generator(pool, negative, 1), Catch::Contains("part skip"));
}

}  // namespace tuv::test
