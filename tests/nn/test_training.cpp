// Training with the network engine end to end (host/nn/model.hpp, data_parallel.hpp): a small
// convolutional net fits a 16x16 UV field until its loss falls 100x; save -> load -> continue
// gives the same bits as never stopping, in one shard or two; two devices give the same weights
// as one; bad checkpoints are refused.
#include <catch2/catch.hpp>

#include <cmath>

#include "host/core/errors.hpp"
#include "host/nn/activation.hpp"
#include "host/nn/adam.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/data_parallel.hpp"
#include "host/nn/loss.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
constexpr int kSize = 16, kImages = 4;

// conv 3x3 (2 -> 16) - LeakyReLU - conv 3x3 (16 -> 16) - LeakyReLU - conv 3x3 (16 -> 2), an L2 loss.
class TinyNet : public Model {
 public:
  TinyNet(TensorPool& pool, uint64_t seed)
      : pool(pool),
        conv1(pool, {2, 16, 3, 1, 1, true}),
        conv2(pool, {16, 16, 3, 1, 1, true}),
        conv3(pool, {16, 2, 3, 1, 1, true}),
        act(pool.device(), Activation::LeakyReLU, 0.2),
        l2(pool, Distance::L2) {
    conv1.initialise(seed, 0.2);
    conv2.initialise(seed + 1, 0.2);
    conv3.initialise(seed + 2, 1);  // linear output: gain 1
  }

  std::vector<std::pair<std::string, Tensor*>> namedParameters() override {
    std::vector<std::pair<std::string, Tensor*>> p;
    int i = 1;
    for (Conv2d* c : {&conv1, &conv2, &conv3}) {
      p.emplace_back("conv" + std::to_string(i) + ".weight", &c->weight);
      p.emplace_back("conv" + std::to_string(i++) + ".bias", &c->bias);
    }
    return p;
  }
  std::vector<Tensor*> gradients() override {
    return {&conv1.dWeight, &conv1.dBias, &conv2.dWeight, &conv2.dBias, &conv3.dWeight, &conv3.dBias};
  }

  // The L2 loss of (x, target) times `weight` (a device scalar), its gradients in gradients().
  Tensor lossAndGradients(const Tensor& x, const Tensor& target, double weight) {
    const int64_t n = x.shape()[0];
    Tensor h1(pool, {n, 16, kSize, kSize}), a1(pool, h1.shape()), h2(pool, h1.shape()), a2(pool, h1.shape());
    Tensor y(pool, target.shape()), dy(pool, y.shape()), da2(pool, h1.shape()), dh2(pool, h1.shape());
    Tensor da1(pool, h1.shape()), dh1(pool, h1.shape());
    conv1.forward(x, h1);
    act.forward(h1, a1);
    conv2.forward(a1, h2);
    act.forward(h2, a2);
    conv3.forward(a2, y);
    Tensor loss = l2.forward(y, target);
    l2.backward(y, target, nullptr, weight, dy);
    conv3.backward(a2, dy, &da2);
    act.backward(h2, da2, dh2);
    conv2.backward(a1, dh2, &da1);
    act.backward(h1, da1, dh1);
    conv1.backward(x, dh1, nullptr);
    return loss;
  }

  TensorPool& pool;
  Conv2d conv1, conv2, conv3;
  ActivationLayer act;
  DistanceLoss l2;
};

// Input: the pixel coordinates of image i (shifted by i); target: a smooth UV field of them.
struct Field {
  HostTensor input, target;
};
Field field(int begin, int end) {
  Field f{{{end - begin, 2, kSize, kSize}, {}}, {{end - begin, 2, kSize, kSize}, {}}};
  for (int i = begin; i < end; ++i)
    for (int c = 0; c < 2; ++c)
      for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
          const double u = (x + 0.5 * i) / kSize, v = (y + 0.25 * i) / kSize;
          f.input.data.push_back(static_cast<float>(c == 0 ? u : v));
          const double t = c == 0 ? 0.2 + 0.6 * u + 0.1 * v * v : 0.9 - 0.5 * v + 0.1 * std::sin(3 * u);
          f.target.data.push_back(static_cast<float>(t));
        }
  return f;
}

AdamOptions fastAdam() {
  AdamOptions o;
  o.rate = 3e-3;
  o.beta1 = 0.9;
  return o;
}

// The tiny net trained data-parallel: shard s on its own replica on devices[s mod D], Adam on
// shard 0's, its weights and Adam's state in a checkpoint and back.
struct TinyTraining {
  TinyTraining(const std::vector<Device*>& devices, uint64_t seed, int shards) : parallel(kImages, shards) {
    for (int s = 0; s < shards; ++s) {
      pools.push_back(std::make_unique<TensorPool>(*devices[s % devices.size()]));
      nets.push_back(std::make_unique<TinyNet>(*pools.back(), seed));
    }
    adam = std::make_unique<Adam>(*pools[0], fastAdam(), model().parameters());
  }
  TinyNet& model() { return *nets[0]; }
  std::vector<Model*> modelsOf(int shard) { return {nets[shard].get()}; }

  // Each shard: its images' mean L2; the batch's loss: the shards' weighted by their shares.
  double step() {
    std::vector<double> losses(parallel.shards());
    parallel.step(
        [&](int shard) {
          TinyNet& net = *nets[shard];
          const Field f = field(parallel.first(shard), parallel.first(shard) + parallel.count(shard));
          Tensor x = Tensor::fromHost(net.pool, f.input), target = Tensor::fromHost(net.pool, f.target);
          losses[shard] = net.lossAndGradients(x, target, 1).download()[0];
        },
        [&](int shard) { return modelsOf(shard); }, [&] { adam->step(model().gradients()); });
    double total = 0;
    for (int s = 0; s < parallel.shards(); ++s) total += parallel.share(s) * losses[s];
    return total;
  }
  void save(Checkpoint& c) {
    saveWeights(model(), c);
    adam->save(c);
  }
  // Refuses (InputError naming `file`) a checkpoint with missing, extra or other-shaped tensors.
  void load(const Checkpoint& c, const fs::path& file) {
    std::map<std::string, std::vector<int64_t>> expected = weightShapes(model());
    expected.merge(adam->stateShapes());
    checkCheckpointShapes(file, c, expected);
    adam->load(c, file);
    loadWeights(model(), c, file);
    parallel.broadcast([&](int shard) { return modelsOf(shard); });
  }

  DataParallel parallel;
  std::vector<std::unique_ptr<TensorPool>> pools;
  std::vector<std::unique_ptr<TinyNet>> nets;
  std::unique_ptr<Adam> adam;
};

std::vector<std::vector<float>> weightsOf(Model& model) {
  std::vector<std::vector<float>> w;
  for (Tensor* p : model.parameters()) w.push_back(p->download());
  return w;
}
}  // namespace

TEST_CASE("training: a small conv net fits a 16x16 UV field until its loss falls 100x", "[nn]") {
  TinyTraining training({&testDevice(0)}, 7, 1);
  const double first = training.step();
  double last = first;
  int steps = 1;
  for (; steps < 1500 && last > first / 100; ++steps) last = training.step();
  INFO("loss " << first << " -> " << last << " after " << steps << " steps");
  CHECK(last <= first / 100);
}

TEST_CASE("training: save -> load -> continue gives the same bits as never stopping", "[nn]") {
  const fs::path dir = freshDir("nn_training_resume");
  for (int shards : {1, 2}) {
    INFO(shards << " shard(s)");
    TinyTraining straight({&testDevice(0)}, 3, shards);
    for (int i = 0; i < 6; ++i) straight.step();
    const fs::path file = dir / ("step3-" + std::to_string(shards) + ".safetensors");
    {
      TinyTraining first({&testDevice(0)}, 3, shards);
      for (int i = 0; i < 3; ++i) first.step();
      Checkpoint c;
      first.save(c);
      writeCheckpoint(file, c);
    }
    TinyTraining resumed({&testDevice(0)}, 99, shards);  // other initial weights
    resumed.load(readCheckpoint(file), file);
    CHECK(resumed.adam->steps() == 3);
    for (int i = 0; i < 3; ++i) resumed.step();
    CHECK(weightsOf(resumed.model()) == weightsOf(straight.model()));
  }
}

TEST_CASE("training: two devices give the same weights after 10 steps as one", "[nn]") {
  if (testDeviceCount() < 2) {
    WARN("skipped: one OpenCL device (tests/main.cpp asks PoCL for two unless POCL_DEVICES is set)");
    return;
  }
  TinyTraining one({&testDevice(0)}, 5, 2);
  TinyTraining two({&testDevice(0), &testDevice(1)}, 5, 2);
  for (int i = 0; i < 10; ++i) {
    const double a = one.step(), b = two.step();
    CHECK(a == b);
  }
  CHECK(weightsOf(one.model()) == weightsOf(two.model()));
}

TEST_CASE("training: checkpoints of another model or with tensors missing are refused", "[nn][bad-input]") {
  const fs::path dir = freshDir("nn_training_bad");
  TinyTraining training({&testDevice(0)}, 1, 1);
  Checkpoint good;
  training.save(good);
  Checkpoint missing = good;
  missing.tensors.erase("conv2.bias");
  CHECK_THROWS_WITH(training.load(missing, dir / "m.safetensors"), Catch::Contains("conv2.bias"));
  Checkpoint otherShape = good;
  otherShape.tensors["conv1.weight"].shape = {16, 2, 9};
  CHECK_THROWS_WITH(training.load(otherShape, dir / "s.safetensors"), Catch::Contains("conv1.weight"));
  Checkpoint noState = good;
  noState.metadata.clear();
  CHECK_THROWS_WITH(training.load(noState, dir / "n.safetensors"), Catch::Contains("optimizer state"));
}

}  // namespace tuv::test
