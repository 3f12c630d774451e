#include "host/networks/training_set.hpp"

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/nn/channels.hpp"
#include "host/nn/init.hpp"
#include "host/nn/onehot.hpp"

namespace tuv {

namespace {
// The frames' I, U, V planes, every k-th pixel, frames x 3 x h x w; InputError for a file of
// another size than the first.
HostTensor loadFrames(const std::vector<fs::path>& files, int every, int& height, int& width,
                      const UvInputMap& map = {}) {
  HostTensor t;
  for (const fs::path& file : files) {
    const UvMap m = map.apply(readIuv(file));
    const int h = (m.height() + every - 1) / every, w = (m.width() + every - 1) / every;
    if (t.data.empty()) {
      height = h;
      width = w;
    } else if (h != height || w != width) {
      throw InputError(file.string(), "is " + std::to_string(m.width()) + "x" + std::to_string(m.height()) +
                                          ", the first frame another size");
    }
    const size_t at = t.data.size();
    t.data.resize(at + size_t(3) * h * w);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const size_t p = size_t(y) * w + x;
        const cv::Vec2f uv = m.uv.at<cv::Vec2f>(y * every, x * every);
        t.data[at + p] = m.part.at<uint8_t>(y * every, x * every);
        t.data[at + size_t(h) * w + p] = uv[0];
        t.data[at + 2 * size_t(h) * w + p] = uv[1];
      }
  }
  t.shape = {int64_t(files.size()), 3, height, width};
  return t;
}
}  // namespace

TrainingSet::TrainingSet(TensorPool& pool, const std::vector<fs::path>& raw, const std::vector<fs::path>& target,
                         int every, bool partsIn, const UvInputMap& inputMap, int context)
    : pool_(pool), partsIn_(partsIn), context_(context), augment_(pool) {
  if (every < 1) throw UsageError("training set: keep every k-th pixel with k >= 1");
  if (context < 0) throw UsageError("training set: a context of k >= 0 frames on each side");
  if (raw.size() != target.size()) throw UsageError("training set: one target IUV per raw IUV");
  if (raw.size() < 3) throw UsageError("training set: at least 3 frames (one triplet)");
  int h = 0, w = 0;
  const HostTensor rawHost = loadFrames(raw, every, height_, width_, inputMap);
  const HostTensor targetHost = loadFrames(target, every, h, w);
  if (h != height_ || w != width_) throw InputError(target[0].string(), "is not the size of the raw IUV");
  frames_ = static_cast<int>(raw.size());
  every_ = every;
  raw_ = Tensor::fromHost(pool, rawHost);
  target_ = Tensor::fromHost(pool, targetHost);
}

void TrainingSet::addFrames(const std::vector<fs::path>& frames) {
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  for (const fs::path& f : frames) {
    images.push_back(readImage(f));
    names.push_back(f.string());
  }
  addFrames(images, names);
}

void TrainingSet::addFrames(const std::vector<cv::Mat>& images, const std::vector<std::string>& names) {
  if (images.size() != size_t(frames_) || names.size() != images.size())
    throw UsageError("training set: one frame per IUV");
  HostTensor t{{frames_, 3, height_, width_}, {}};
  const size_t plane = size_t(height_) * width_;
  t.data.resize(images.size() * 3 * plane);
  for (size_t i = 0; i < images.size(); ++i) {
    cv::Mat image = images[i];
    if (image.depth() != CV_8U) throw InputError(names[i], "is not an 8-bit image");
    if (image.channels() != 3)
      cv::cvtColor(image, image, image.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
    if ((image.rows + every_ - 1) / every_ != height_ || (image.cols + every_ - 1) / every_ != width_)
      throw InputError(names[i], "is not the size of its IUV");
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const cv::Vec3b c = image.at<cv::Vec3b>(y * every_, x * every_);
        for (int k = 0; k < 3; ++k) t.data[(i * 3 + k) * plane + size_t(y) * width_ + x] = c[k] / 255.0f;
      }
  }
  images_ = Tensor::fromHost(pool_, t);
}

Tensor TrainingSet::frameInput(const std::vector<TripletDraw>& draws, int offset, int crop) {
  const int64_t items = kTripletFrames * int64_t(draws.size());
  auto shaped = [&](int channels) { return std::vector<int64_t>{items, channels, crop, crop}; };
  Tensor raw(pool_, shaped(3));
  if (offset == 0) {
    augment_.cropTriplets(raw_, draws, raw);
  } else {  // frame-major, as cropTriplets orders them
    std::vector<CropWindow> windows;
    for (int t = 0; t < kTripletFrames; ++t)
      for (const TripletDraw& d : draws)
        windows.push_back({std::clamp(d.window.source + t + offset, 0, frames_ - 1), d.window.y, d.window.x});
    augment_.crop(raw_, windows, raw);
  }
  Channels channels(pool_.device());
  Tensor rawParts(pool_, shaped(1)), rawUv(pool_, shaped(2));
  channels.split(raw, {&rawParts, &rawUv});
  if (!partsIn_) return rawUv;
  Tensor oneHot(pool_, shaped(kPartClasses)), input(pool_, shaped(kPartClasses + 2));
  OneHot(pool_.device()).forward(rawParts, oneHot);
  channels.concat({&oneHot, &rawUv}, input);
  return input;
}

void TrainingSet::drawOnPerson(double share) {
  if (!(share >= 0 && share <= 1)) throw UsageError("training set: a person share between 0 and 1");
  personShare_ = share;
  if (share == 0 || !personSums_.empty()) return;
  const HostTensor target = target_.toHost();
  const size_t plane = size_t(height_) * width_;
  for (int i = 0; i < frames_; ++i) {
    cv::Mat person(height_, width_, CV_8UC1);
    for (size_t p = 0; p < plane; ++p) person.data[p] = target.data[size_t(i) * 3 * plane + p] > 0;
    cv::Mat sums;
    cv::integral(person, sums, CV_32S);
    personSums_.push_back(sums);
  }
}

double TrainingSet::personShareOf(const CropWindow& w, int crop) const {
  const cv::Mat& s = personSums_[size_t(w.source)];
  const int y1 = w.y + crop, x1 = w.x + crop;
  const int inside = s.at<int>(y1, x1) - s.at<int>(w.y, x1) - s.at<int>(y1, w.x) + s.at<int>(w.y, w.x);
  return double(inside) / (double(crop) * crop);
}

void TrainingSet::moveOntoPerson(std::vector<TripletDraw>& draws, uint64_t seed, int first, int crop) const {
  for (size_t i = 0; i < draws.size(); ++i) {
    // Each triplet's own stream, from the batch's seed and its index in the whole batch, so
    // that a shard draws what the whole batch does.
    SplitMix64 rng{seed ^ (0xD1B54A32D192ED03ull * (uint64_t(first) + i + 1))};
    CropWindow& w = draws[i].window;
    for (int k = 0; k < kPersonRedraws && personShareOf(w, crop) < personShare_; ++k) {
      w.y = rng.below(height_ - crop);  // the official draw's range
      w.x = rng.below(width_ - crop);
    }
  }
}

TripletBatch TrainingSet::batch(uint64_t seed, int triplets, int crop) {
  return batch(seed, triplets, crop, 0, triplets);
}

TripletBatch TrainingSet::batch(uint64_t seed, int triplets, int crop, int first, int count, const TransformRanges& f) {
  if (first < 0 || count < 1 || first + count > triplets) throw Error("training set: a shard outside the batch");
  const std::vector<TripletDraw> all = drawTriplets(seed, triplets, frames_, height_, width_, crop, crop, f);
  std::vector<TripletDraw> draws(all.begin() + first, all.begin() + first + count);
  if (personShare_ > 0) moveOntoPerson(draws, seed, first, crop);
  const int64_t items = 3 * int64_t(count);
  auto shaped = [&](int channels) { return std::vector<int64_t>{items, channels, crop, crop}; };
  Tensor target(pool_, shaped(3));
  augment_.cropTriplets(target_, draws, target);
  Channels channels(pool_.device());
  TripletBatch b;
  std::vector<Tensor> frames;  // frame t, then its neighbours (GeneratorShape::context)
  for (int offset : contextOffsets(context_)) frames.push_back(frameInput(draws, offset, crop));
  if (frames.size() == 1) {
    b.input = std::move(frames[0]);
  } else {
    std::vector<const Tensor*> pieces;
    for (const Tensor& f : frames) pieces.push_back(&f);
    b.input = Tensor(pool_, shaped(frames[0].shape()[1] * int64_t(frames.size())));
    channels.concat(pieces, b.input);
  }
  b.parts = Tensor(pool_, shaped(1));
  b.uv = Tensor(pool_, shaped(2));
  channels.split(target, {&b.parts, &b.uv});
  b.real = Tensor(pool_, shaped(3));
  augment_.realTriplets(target_, draws, b.real);
  if (images_.count() > 0) {
    b.image = Tensor(pool_, shaped(3));
    augment_.cropTriplets(images_, draws, b.image);
  }
  return b;
}

}  // namespace tuv
