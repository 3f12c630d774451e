#pragma once
// The frames a generator trains on, on the device: each frame's raw IUV (the
// network's input) and its target IUV (P^f), and batches of triplets drawn from a seed as the
// official next_train_batch draws them (host/nn/augment.hpp: one window and start frame per
// triplet, the real triplets from the target by the random f).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "host/core/files.hpp"
#include "host/networks/generator.hpp"
#include "host/networks/input_map.hpp"
#include "host/networks/phase_one.hpp"
#include "host/nn/augment.hpp"

namespace tuv {

class TrainingSet {
 public:
  // raw[i] and target[i]: frame i's IUV files (PNG or .npy, readIuv), all of one size, at least
  // 3 frames. `every`: keep every k-th pixel in both directions (the official trains on every
  // 4th; nearest, so the parts stay whole). `partsIn`: G's input has the raw parts' one-hot
  // (GeneratorShape::partsIn; false: U, V alone). `inputMap`: the raw U, V through it. `context`:
  // G's input holds frames t-k..t+k (GeneratorShape::context; the first and last frames repeated
  // past the ends). InputError naming the file that does not fit.
  TrainingSet(TensorPool& pool, const std::vector<fs::path>& raw, const std::vector<fs::path>& target, int every = 1,
              bool partsIn = true, const UvInputMap& inputMap = {}, int context = 0);
  // The frames' colours too (images of the IUVs' size; B, G, R in 0..1), for the image terms:
  // TripletBatch::image.
  void addFrames(const std::vector<fs::path>& frames);
  // The same from images in memory (8-bit, B, G, R or B, G, R, A; the alpha is dropped), one per
  // frame; `names` name them in errors.
  void addFrames(const std::vector<cv::Mat>& images, const std::vector<std::string>& names);
  // Not in the official: each triplet's window drawn again (up to kPersonRedraws times, its frame
  // and f kept) until the target's person fills at least `share` of the crop in its first frame
  // (0: the official's uniform windows). Uniform windows over a frame the person fills a quarter
  // of spend most crops on background, where the U, V terms count nothing.
  void drawOnPerson(double share);
  static constexpr int kPersonRedraws = 32;

  int frames() const { return frames_; }
  int height() const { return height_; }
  int width() const { return width_; }
  // `triplets` triplets of crop x crop pixels from `seed`: the same seed, the same batch.
  TripletBatch batch(uint64_t seed, int triplets, int crop);
  // Triplets [first, first + count) of that batch: one shard of a data-parallel step; `f`: the
  // real triplets' random f.
  TripletBatch batch(uint64_t seed, int triplets, int crop, int first, int count, const TransformRanges& f = {});

 private:
  TensorPool& pool_;
  int frames_ = 0, height_ = 0, width_ = 0;
  int every_ = 1;
  bool partsIn_ = true;
  int context_ = 0;
  // G's input for the draws' frames moved by `offset` (clamped to the sequence): one-hot parts
  // and U, V, or U, V alone.
  Tensor frameInput(const std::vector<TripletDraw>& draws, int offset, int crop);
  // The share of a crop x crop window of its frame that the target's person fills.
  double personShareOf(const CropWindow& window, int crop) const;
  // drawOnPerson's redraws of draws [first, first + draws.size()) of the batch of `seed`.
  void moveOntoPerson(std::vector<TripletDraw>& draws, uint64_t seed, int first, int crop) const;
  double personShare_ = 0;
  std::vector<cv::Mat> personSums_;  // per frame: the integral image (CV_32S) of the target's body parts
  Tensor raw_, target_;              // frames x 3 x H x W: I, U, V
  Tensor images_;                    // frames x 3 x H x W: B, G, R (empty without addFrames)
  Augment augment_;
};

}  // namespace tuv
