// The discriminators (host/networks/discriminator.hpp): the official sizes (32 -> 2 x 2), the
// forward against the double reference, the backward against directional central differences
// of that reference (weights and input), accumulation over two batches, refusals.
#include <catch2/catch.hpp>

#include "host/core/errors.hpp"
#include "host/networks/discriminator.hpp"
#include "tests/helpers.hpp"
#include "tests/networks/checks.hpp"
#include "tests/nn/layer_checks.hpp"

namespace tuv::test {

namespace {
DiscriminatorShape tinyShape() { return smallDiscriminator(6, 4); }  // a triplet of U, V, as D_t
}  // namespace

TEST_CASE("discriminator: a 32 x 32 crop gives the official 2 x 2 logits, whatever the kernel", "[nn]") {
  TensorPool pool(testDevice());
  DiscriminatorShape s;
  s.channels = 8;  // the paper's 128 changes no size
  s.kernel = GENERATE(4, 2, 3, 5, 7);
  Discriminator d(pool, s, 1);
  Tensor x(pool, {2, 2, 32, 32});
  CHECK(d.outputShape(x) == std::vector<int64_t>{2, 1, 2, 2});
}

TEST_CASE("discriminator: device forward and backward against the double reference and its central differences",
          "[nn]") {
  TensorPool pool(testDevice());
  DiscriminatorShape shape = tinyShape();
  shape.kernel = GENERATE(4, 3);  // the official's and an odd one (--d-kernel)
  INFO("kernel " << shape.kernel);
  Discriminator d(pool, shape, 3);
  const int n = 3, h = 12, w = 13;
  Tensor x(pool, {n, shape.inputChannels, h, w});
  const std::vector<double> xv = toDouble(randomFloats(x.count(), 4));
  x.upload(std::vector<float>(xv.begin(), xv.end()));
  Tensor logits(pool, d.outputShape(x)), dLogits(pool, logits.shape()), dx(pool, x.shape());
  const std::vector<double> r = toDouble(randomFloats(logits.count(), 5));
  d.forward(x, logits);
  dLogits.upload(std::vector<float>(r.begin(), r.end()));
  d.backward(dLogits, &dx);

  std::vector<std::vector<double>> weights;
  for (Tensor* p : d.parameters()) weights.push_back(toDouble(p->download()));
  const double forwardError = worstNormRelative(logits.download(), discriminatorReference(shape, weights, xv, n, h, w));
  INFO("forward: worst norm-relative error " << forwardError);
  CHECK(forwardError <= 1e-5);

  // L = sum(out r) along a random direction of all the weights, and of the input.
  const std::vector<Tensor*> grads = d.gradients();
  Tensors weightGradients;
  for (Tensor* g : grads) weightGradients.push_back(toDouble(g->download()));
  const Directional dw =
      directionalCheck([&](const Tensors& moved) { return dot(discriminatorReference(shape, moved, xv, n, h, w), r); },
                       weights, weightGradients, 100);
  INFO("weights: device " << dw.analytic << ", central difference " << dw.numeric);
  CHECK(std::abs(dw.analytic - dw.numeric) <= 1e-4 * std::abs(dw.numeric));
  const Directional din = directionalCheck(
      [&](const Tensors& moved) { return dot(discriminatorReference(shape, weights, moved[0], n, h, w), r); }, {xv},
      {toDouble(dx.download())}, 300);
  INFO("input: device " << din.analytic << ", central difference " << din.numeric);
  CHECK(std::abs(din.analytic - din.numeric) <= 1e-4 * std::abs(din.numeric));

  // A second batch's backward with Accumulate adds to the gradients (here: the same batch).
  std::vector<std::vector<float>> once;
  for (Tensor* g : grads) once.push_back(g->download());
  d.forward(x, logits);
  d.backward(dLogits, nullptr, GradientMode::Accumulate);
  double worst = 0;
  for (size_t i = 0; i < grads.size(); ++i) {
    std::vector<double> twice = toDouble(once[i]);
    for (double& v : twice) v *= 2;
    worst = std::max(worst, worstNormRelative(grads[i]->download(), twice));
  }
  INFO("accumulated: worst norm-relative error " << worst);
  CHECK(worst <= 1e-6);
}

TEST_CASE("discriminator: inputs too small and a backward before any forward are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Discriminator d(pool, tinyShape(), 1);
  Tensor dLogits(pool, {1, 1, 2, 2});
  CHECK_THROWS_WITH(d.backward(dLogits, nullptr), Catch::Contains("before forward"));
  Tensor tiny(pool, {1, 6, 1, 1});
  CHECK_THROWS_AS(d.outputShape(tiny), Error);
  Tensor wrong(pool, {1, 5, 16, 16});
  CHECK_THROWS_AS(d.outputShape(wrong), Error);
}

}  // namespace tuv::test
