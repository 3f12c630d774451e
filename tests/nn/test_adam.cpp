// The network engine's Adam (host/nn/adam.hpp) against its C++ reference, with and without
// clipping, and the seeded initialisation (host/nn/init.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>

#include "host/core/errors.hpp"
#include "host/nn/adam.hpp"
#include "host/nn/init.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
double maxRelativeError(const HostTensor& a, const HostTensor& b) {
  double worst = 0;
  for (size_t i = 0; i < a.data.size(); ++i)
    worst = std::max(worst, std::abs(double(a.data[i]) - b.data[i]) / std::max(1e-3, std::abs(double(b.data[i]))));
  return worst;
}

// Three steps of `options` on two parameter tensors (a conv weight and a bias, gradients drawn
// afresh each step) on the device and in the reference; returns the worst relative difference
// of the weights and the gradient norm of the last step (device, reference).
struct AdamRun {
  double worst = 0, deviceNorm = 0, referenceNorm = 0;
  std::vector<HostTensor> weights;
};
AdamRun runAdam(Device& device, const AdamOptions& options) {
  TensorPool pool(device);
  std::vector<HostTensor> w{heNormal({8, 3, 3, 3}, 27, 0.2, 1), xavierUniform({8}, 27, 8, 2)};
  std::vector<HostTensor> m, v;
  for (const HostTensor& t : w) {
    m.push_back({t.shape, std::vector<float>(t.count(), 0.0f)});
    v.push_back(m.back());
  }
  Tensor w0 = Tensor::fromHost(pool, w[0]), w1 = Tensor::fromHost(pool, w[1]);
  Adam adam(pool, options, {&w0, &w1});
  AdamRun run;
  for (int t = 1; t <= 3; ++t) {
    std::vector<HostTensor> g{heNormal({8, 3, 3, 3}, 3, 0, 10 + t), heNormal({8}, 1, 0, 20 + t)};
    Tensor g0 = Tensor::fromHost(pool, g[0]), g1 = Tensor::fromHost(pool, g[1]);
    adam.step({&g0, &g1});
    adamReference(w, g, m, v, t, options, &run.referenceNorm);
  }
  run.deviceNorm = adam.lastGradientNorm();
  run.weights = {w0.toHost(), w1.toHost()};
  run.worst = std::max(maxRelativeError(run.weights[0], w[0]), maxRelativeError(run.weights[1], w[1]));
  return run;
}
}  // namespace

TEST_CASE("adam: three device steps equal the reference within 1e-5, the same bits every run", "[nn]") {
  AdamOptions options;
  options.rate = 1e-2;  // steps large enough to be seen against float rounding
  const AdamRun a = runAdam(testDevice(), options);
  INFO("worst relative difference " << a.worst);
  CHECK(a.worst <= 1e-5);
  CHECK(a.deviceNorm == Approx(a.referenceNorm).epsilon(1e-5));
  const AdamRun b = runAdam(testDevice(), options);
  for (size_t i = 0; i < a.weights.size(); ++i)
    CHECK(std::memcmp(a.weights[i].data.data(), b.weights[i].data.data(), a.weights[i].data.size() * 4) == 0);
}

TEST_CASE("adam: gradient-norm clipping scales every gradient by one factor, as the reference does", "[nn]") {
  AdamOptions options;
  options.rate = 1e-2;
  options.clipNorm = 0.5;  // well under the gradients' norm (about 13)
  const AdamRun clipped = runAdam(testDevice(), options);
  CHECK(clipped.referenceNorm > 5);
  CHECK(clipped.worst <= 1e-5);
  options.clipNorm = 0;
  const AdamRun free = runAdam(testDevice(), options);
  CHECK(free.worst <= 1e-5);
  bool differ = false;  // Adam is scale-invariant only without epsilon and across steps of equal scale
  for (size_t i = 0; i < free.weights[0].data.size(); ++i)
    differ = differ || free.weights[0].data[i] != clipped.weights[0].data[i];
  CHECK(differ);
}

TEST_CASE("adam: save -> load -> continue gives the same bits as never stopping", "[nn][checkpoint]") {
  const fs::path dir = freshDir("adam_resume");
  TensorPool pool(testDevice());
  AdamOptions options;
  options.rate = 1e-2;
  options.clipNorm = 5;
  auto gradient = [&](int t) { return Tensor::fromHost(pool, heNormal({6, 5}, 2, 0, 100 + t)); };
  // Uninterrupted: four steps.
  Tensor w = Tensor::fromHost(pool, heNormal({6, 5}, 5, 0.2, 9));
  Adam adam(pool, options, {&w});
  for (int t = 1; t <= 4; ++t) {
    Tensor g = gradient(t);
    adam.step({&g});
  }
  const std::vector<float> straight = w.download();
  // Two steps, a checkpoint on disk, then a fresh optimizer from it for the other two.
  Tensor w2 = Tensor::fromHost(pool, heNormal({6, 5}, 5, 0.2, 9));
  {
    Adam first(pool, options, {&w2});
    for (int t = 1; t <= 2; ++t) {
      Tensor g = gradient(t);
      first.step({&g});
    }
    Checkpoint c;
    c.tensors["w"] = w2.toHost();
    first.save(c);
    writeCheckpoint(dir / "ckpt.safetensors", c);
  }
  const Checkpoint c = readCheckpoint(dir / "ckpt.safetensors");
  Tensor w3 = Tensor::fromHost(pool, c.tensors.at("w"));
  Adam second(pool, options, {&w3});
  second.load(c, dir / "ckpt.safetensors");
  CHECK(second.steps() == 2);
  for (int t = 3; t <= 4; ++t) {
    Tensor g = gradient(t);
    second.step({&g});
  }
  const std::vector<float> resumed = w3.download();
  CHECK(std::memcmp(straight.data(), resumed.data(), straight.size() * 4) == 0);
  // State for other parameters is refused, naming the file.
  Tensor other(pool, {7});
  Adam wrong(pool, options, {&other});
  CHECK_THROWS_WITH(
      wrong.load(c, dir / "ckpt.safetensors"),
      Catch::Contains("ckpt.safetensors") && Catch::Contains("'adam.m.0' is missing or of another shape"));
  Checkpoint noState;
  CHECK_THROWS_WITH(wrong.load(noState, "x.safetensors"), Catch::Contains("holds no optimizer state"));
}

TEST_CASE("adam: gradients of another shape or number are refused", "[nn][bad-input]") {
  TensorPool pool(testDevice());
  Tensor w(pool, {4});
  w.upload({1, 2, 3, 4});
  Adam adam(pool, AdamOptions{}, {&w});
  Tensor g(pool, {5});
  CHECK_THROWS_AS(adam.step({&g}), Error);
  CHECK_THROWS_AS(adam.step({}), Error);
}

TEST_CASE("init: the same seed gives the same bits, and He and Xavier have their variances", "[nn]") {
  const HostTensor a = heNormal({128, 128, 7, 7}, 128 * 49, 0.2, 7), b = heNormal({128, 128, 7, 7}, 128 * 49, 0.2, 7);
  CHECK(std::memcmp(a.data.data(), b.data.data(), a.data.size() * 4) == 0);
  const HostTensor c = heNormal({128, 128, 7, 7}, 128 * 49, 0.2, 8);
  CHECK(std::memcmp(a.data.data(), c.data.data(), a.data.size() * 4) != 0);
  auto moments = [](const HostTensor& t, double& mean, double& sd) {
    double s = 0, s2 = 0;
    for (float x : t.data) s += x, s2 += double(x) * x;
    mean = s / t.data.size();
    sd = std::sqrt(s2 / t.data.size() - mean * mean);
  };
  double mean = 0, sd = 0;
  moments(a, mean, sd);  // 802816 values: the sample sd is within 0.2 % of sigma
  const double sigma = std::sqrt(2.0 / (1 + 0.04) / (128 * 49));
  CHECK(std::abs(mean) < 0.01 * sigma);
  CHECK(sd == Approx(sigma).epsilon(0.01));
  const HostTensor u = xavierUniform({256, 256}, 256, 256, 3);
  moments(u, mean, sd);
  const double bound = std::sqrt(6.0 / 512);
  CHECK(sd == Approx(bound / std::sqrt(3.0)).epsilon(0.01));
  for (float x : u.data) REQUIRE(std::abs(x) <= bound);
  CHECK_THROWS_AS(heNormal({4}, 0, 0, 1), Error);
}

}  // namespace tuv::test
