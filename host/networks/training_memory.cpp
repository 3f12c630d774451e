#include "host/networks/training_memory.hpp"

#include <algorithm>

#include "host/networks/inference.hpp"
#include "host/nn/conv2d.hpp"
#include "host/nn/render.hpp"

namespace tuv {

namespace {
constexpr uint64_t kFloat = sizeof(float);
// Per parameter, measured as peak resident memory on PoCL 3.1 (tuv train v3 on the synthetic
// run with --d-channels 128..384, --d-kernel 4 and 7: 50-52 B more per parameter, 54 counted): its value,
// gradient, Adam's m and v, the packed copies each convolution makes of it forward and backward,
// and the gradient's partial sums by slice.
constexpr uint64_t kBytesPerParameter = 54;
// The process itself: the driver and its compiler, the kernels (the cpu preset's whole training
// peaks at 0.88 GB, of which this is what the counts below do not explain).
constexpr uint64_t kProcessBytes = uint64_t(400) << 20;
// Per frame pixel on the device: raw IUV, P^f and (v3) the masked frame, 3 floats each.
constexpr uint64_t kFrameFloats = 3;

int64_t discriminatorParameters(const DiscriminatorShape& s) {
  const int64_t taps = int64_t(s.kernel) * s.kernel, c = s.channels;
  return taps * s.inputChannels * c + c + s.blocks * (taps * c * c + c) + c + 1;
}

// Floats a discriminator keeps per pixel of its input: the first convolution's output and its
// ReLU at full size, then each block's conv, norm and ReLU at a quarter of the one before.
double discriminatorFloatsPerPixel(const DiscriminatorShape& s) {
  double floats = 2.0 * s.channels, scale = 1;
  for (int b = 0; b < s.blocks; ++b) floats += 3.0 * s.channels * (scale /= 4);
  return floats;
}

// One image's im2col panels for a k x k convolution of `in` channels over `pixels` outputs.
uint64_t columnsOf(int kernel, int in, int64_t pixels) { return kFloat * uint64_t(kernel) * kernel * in * pixels; }
}  // namespace

uint64_t trainingProcessBytes() { return kProcessBytes; }

ReplicaMemory replicaMemory(const TrainOptions& options, int triplets, int64_t framePixels) {
  const GeneratorShape g = options.generatorShape();
  const DiscriminatorShape ds[] = {options.discriminatorShape(2), options.discriminatorShape(6),
                                   options.discriminatorShape(3 * kRenderChannels)};
  const int64_t crops = 3 * int64_t(triplets), pixels = int64_t(options.crop) * options.crop;
  ReplicaMemory m;
  int64_t parameters = g.parameterCount(), largestWeights = int64_t(g.kernel) * g.kernel * g.channels * g.channels;
  // D_s sees every crop, D_t and D_img one stack a triplet: at most all three's state at once.
  double dFloats = 0;
  for (const DiscriminatorShape& d : ds) {
    parameters += discriminatorParameters(d);
    largestWeights = std::max<int64_t>(largestWeights, int64_t(d.kernel) * d.kernel * d.channels * d.channels);
    dFloats += discriminatorFloatsPerPixel(d) * double(d.inputChannels == 2 ? crops : triplets);
  }
  m.parameters = kBytesPerParameter * uint64_t(parameters);
  const uint64_t gForward = uint64_t(generatorBytesPerPixel(g)) * crops * pixels;
  const uint64_t dForward = static_cast<uint64_t>(kFloat * dFloats * double(pixels));
  m.activations = 2 * (gForward + dForward);
  // The budget a convolution cuts its chunks of images to, or one image's columns when larger,
  // about three times in the backward pass (ConvOptions).
  const DiscriminatorShape& widest = ds[2];
  const uint64_t chunk = std::max({uint64_t(ConvOptions().columnBudget), columnsOf(g.kernel, g.channels, pixels),
                                   columnsOf(widest.kernel, widest.channels, pixels / 4)});
  m.columns = 3 * chunk;
  m.hostCopy = m.data + kFloat * uint64_t(parameters);
  m.data = kFloat * kFrameFloats * (options.usesImages() ? 3 : 2) * uint64_t(framePixels);
  m.largestBuffer = std::max({kFloat * uint64_t(largestWeights), chunk,
                              uint64_t(generatorBytesPerPixel(g) / (4 * int64_t(g.blocks) + 4)) * crops * pixels});
  return m;
}

}  // namespace tuv
