// The training set (host/networks/training_set.hpp) on a synthetic sequence: batches are the
// frames' pixels at the drawn windows (raw one-hot and U, V in, the target's parts and U, V
// out; the raw U, V through an input map when given), the same seed gives the same batch, bad
// sets are refused naming the file.
#include <algorithm>

#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>

#include "host/core/errors.hpp"
#include "host/io/frames.hpp"
#include "host/io/iuv_io.hpp"
#include "host/networks/training_set.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
struct SynthFiles {
  std::vector<fs::path> raw, target, frames;
};
SynthFiles synthFiles(const std::string& name, int frames) {
  const fs::path dir = makeSynth(freshDir(name), frames, 64);
  SynthFiles f{listIuvFiles(dir / "iuv"), listIuvFiles(dir / "gt" / "iuv"), {}};
  for (const auto& e : fs::directory_iterator(dir / "frames")) f.frames.push_back(e.path());
  naturalSort(f.frames);
  return f;
}

constexpr int kTriplets = 2, kCrop = 12;  // the batch of the test below
const size_t kPlane = size_t(kCrop) * kCrop;

// f's ranges (TrainOptions::transforms) reach the real triplets: with none, each is its start
// frame's target three times; the rest of the batch (`batch`, its input `input`) is as it was.
void checkRealTriplets(TrainingSet& set, const SynthFiles& files, const std::vector<TripletDraw>& draws,
                       TripletBatch& batch, const std::vector<float>& input) {
  const int triplets = kTriplets, crop = kCrop;
  const size_t plane = kPlane;
  TransformRanges none{0, 0, 0};
  TripletBatch still = set.batch(9, triplets, crop, 0, triplets, none);
  CHECK(still.input.download() == input);
  const std::vector<float> real = still.real.download();
  CHECK(real != batch.real.download());
  for (int b = 0; b < triplets; ++b) {
    const CropWindow& win = draws[b].window;
    const UvMap start = readIuv(files.target[win.source]);
    for (int t = 0; t < 3; ++t)
      for (int y = 0; y < crop; ++y)
        for (int x = 0; x < crop; ++x) {
          const size_t p = size_t(y) * crop + x, item = size_t(t) * triplets + b;
          INFO("triplet " << b << " frame " << t << " pixel " << x << "," << y);
          REQUIRE(real[(item * 3 + 1) * plane + p] == start.uv.at<cv::Vec2f>(2 * (win.y + y), 2 * (win.x + x))[0]);
        }
  }
}

// The SMPL-style input (--input uv): the same batch's raw U, V alone.
void checkUvInput(TensorPool& pool, const SynthFiles& files, const std::vector<float>& input,
                  const std::vector<float>& parts) {
  const int triplets = kTriplets, crop = kCrop;
  const size_t plane = kPlane;
  TrainingSet uvOnly(pool, files.raw, files.target, 2, false);
  TripletBatch uvBatch = uvOnly.batch(9, triplets, crop);
  REQUIRE(uvBatch.input.shape() == std::vector<int64_t>{6, 2, crop, crop});
  const std::vector<float> uvInput = uvBatch.input.download();
  for (size_t item = 0; item < 6; ++item)
    REQUIRE(std::equal(uvInput.begin() + item * 2 * plane, uvInput.begin() + (item + 1) * 2 * plane,
                       input.begin() + (item * 27 + 25) * plane));
  CHECK(uvBatch.parts.download() == parts);
}

// With an input map: G's input U, V are the raw ones through it, the rest as it was.
void checkInputMap(TensorPool& pool, const SynthFiles& files, const std::vector<TripletDraw>& draws,
                   const std::vector<float>& input, const std::vector<float>& uv) {
  const int triplets = kTriplets, crop = kCrop;
  const size_t plane = kPlane;
  const UvInputMap map = UvInputMap::fit(files.raw, files.target, 2);
  REQUIRE_FALSE(map.coefficients[1].empty());
  TrainingSet mappedSet(pool, files.raw, files.target, 2, true, map);
  TripletBatch mapped = mappedSet.batch(9, triplets, crop);
  const std::vector<float> mappedInput = mapped.input.download();
  size_t moved = 0;
  for (int b = 0; b < triplets; ++b)
    for (int t = 0; t < 3; ++t) {
      const CropWindow& win = draws[b].window;
      const UvMap raw = map.apply(readIuv(files.raw[win.source + t]));
      const size_t item = size_t(t) * triplets + b;
      for (int y = 0; y < crop; ++y)
        for (int x = 0; x < crop; ++x) {
          const size_t p = size_t(y) * crop + x, u = (item * 27 + 25) * plane + p;
          REQUIRE(mappedInput[u] == raw.uv.at<cv::Vec2f>(2 * (win.y + y), 2 * (win.x + x))[0]);
          REQUIRE(mappedInput[u + plane] == raw.uv.at<cv::Vec2f>(2 * (win.y + y), 2 * (win.x + x))[1]);
          moved += mappedInput[u] != input[u];
        }
    }
  CHECK(moved > 0);
  for (size_t item = 0; item < 6; ++item)  // the parts' one-hot as without the map
    CHECK(std::equal(mappedInput.begin() + item * 27 * plane, mappedInput.begin() + (item * 27 + 25) * plane,
                     input.begin() + item * 27 * plane));
  CHECK(mapped.uv.download() == uv);  // the target
}
}  // namespace

TEST_CASE("training set: a batch holds the frames' pixels at the drawn windows", "[nn]") {
  const SynthFiles files = synthFiles("training_set_batch", 5);
  REQUIRE(files.raw.size() == 5);
  TensorPool pool(testDevice());
  TrainingSet set(pool, files.raw, files.target, 2);
  set.addFrames(files.frames);
  CHECK(set.height() == 32);
  CHECK(set.width() == 32);
  const int triplets = kTriplets, crop = kCrop;
  TripletBatch batch = set.batch(9, triplets, crop);
  CHECK(batch.input.shape() == std::vector<int64_t>{6, 27, crop, crop});
  const std::vector<float> input = batch.input.download(), parts = batch.parts.download(), uv = batch.uv.download();
  const std::vector<float> colours = batch.image.download();
  const std::vector<TripletDraw> draws = drawTriplets(9, triplets, 5, 32, 32, crop, crop);
  const size_t plane = kPlane;
  for (int b = 0; b < triplets; ++b)
    for (int t = 0; t < 3; ++t) {
      const CropWindow& win = draws[b].window;
      const UvMap raw = readIuv(files.raw[win.source + t]), target = readIuv(files.target[win.source + t]);
      const cv::Mat frame = cv::imread(files.frames[win.source + t].string(), cv::IMREAD_COLOR);
      const size_t item = size_t(t) * triplets + b;
      for (int y = 0; y < crop; ++y)
        for (int x = 0; x < crop; ++x) {
          const int sy = 2 * (win.y + y), sx = 2 * (win.x + x);
          const size_t p = size_t(y) * crop + x;
          const int part = raw.part.at<uint8_t>(sy, sx);
          INFO("triplet " << b << " frame " << t << " pixel " << x << "," << y);
          for (int k = 0; k < 25; ++k) REQUIRE(input[(item * 27 + k) * plane + p] == (k == part ? 1.0f : 0.0f));
          REQUIRE(input[(item * 27 + 25) * plane + p] == raw.uv.at<cv::Vec2f>(sy, sx)[0]);
          REQUIRE(input[(item * 27 + 26) * plane + p] == raw.uv.at<cv::Vec2f>(sy, sx)[1]);
          REQUIRE(parts[item * plane + p] == target.part.at<uint8_t>(sy, sx));
          REQUIRE(uv[(item * 2 + 1) * plane + p] == target.uv.at<cv::Vec2f>(sy, sx)[1]);
          REQUIRE(colours[(item * 3 + 2) * plane + p] == frame.at<cv::Vec3b>(sy, sx)[2] / 255.0f);
        }
    }
  TripletBatch again = set.batch(9, triplets, crop), other = set.batch(10, triplets, crop);
  CHECK(again.input.download() == input);
  CHECK(again.real.download() == batch.real.download());
  CHECK(other.input.download() != input);

  checkRealTriplets(set, files, draws, batch, input);
  checkUvInput(pool, files, input, parts);
  checkInputMap(pool, files, draws, input, uv);
}

TEST_CASE("training set: with context, frame t's input then its neighbours', the ends repeated", "[nn]") {
  // Issue 41: G's input holds frames t-k..t+k. With 3 frames every window starts at frame 0, so
  // frame 0's t-1 and frame 2's t+1 fall outside the sequence and repeat the end frames.
  const SynthFiles files = synthFiles("training_set_context", 3);
  TensorPool pool(testDevice());
  for (bool partsIn : {true, false}) {
    INFO("parts in " << partsIn);
    TrainingSet plain(pool, files.raw, files.target, 2, partsIn),
        context(pool, files.raw, files.target, 2, partsIn, {}, 1);
    const int triplets = 2, crop = 10, frame = partsIn ? 27 : 2;
    TripletBatch one = plain.batch(5, triplets, crop), three = context.batch(5, triplets, crop);
    REQUIRE(three.input.shape() == std::vector<int64_t>{6, 3 * frame, crop, crop});
    CHECK(three.uv.download() == one.uv.download());  // the same draws: the same targets
    const std::vector<float> a = one.input.download(), c = three.input.download();
    const size_t plane = size_t(crop) * crop, in = frame * plane;
    // Item i = t * triplets + b is frame t of triplet b; its slices: t, t - 1, t + 1.
    auto slice = [&](const std::vector<float>& v, size_t item, size_t slices, size_t which) {
      const auto begin = v.begin() + (item * slices + which) * in;
      return std::vector<float>(begin, begin + in);
    };
    for (int t = 0; t < 3; ++t)
      for (int b = 0; b < triplets; ++b) {
        INFO("frame " << t << " of triplet " << b);
        const size_t item = size_t(t) * triplets + b;
        CHECK(slice(c, item, 3, 0) == slice(a, item, 1, 0));
        CHECK(slice(c, item, 3, 1) == slice(a, std::max(t - 1, 0) * triplets + b, 1, 0));
        CHECK(slice(c, item, 3, 2) == slice(a, std::min(t + 1, 2) * triplets + b, 1, 0));
      }
  }
}

TEST_CASE("training set: drawn on the person, each first frame's crop holds at least that share of it", "[nn]") {
  const SynthFiles files = synthFiles("training_set_person", 5);
  TensorPool pool(testDevice());
  TrainingSet uniform(pool, files.raw, files.target), onPerson(pool, files.raw, files.target);
  onPerson.drawOnPerson(0.3);
  const int triplets = 16, crop = 16;
  const size_t plane = size_t(crop) * crop;
  // The target's person in frame 0 of triplet b (items 0 .. triplets - 1): its share of the crop.
  auto shares = [&](const TripletBatch& b, int count) {
    const std::vector<float> parts = const_cast<Tensor&>(b.parts).download();
    std::vector<double> s;
    for (int i = 0; i < count; ++i)
      s.push_back(
          std::count_if(parts.begin() + i * plane, parts.begin() + (i + 1) * plane, [](float p) { return p > 0; }) /
          double(plane));
    return s;
  };
  const std::vector<double> before = shares(uniform.batch(3, triplets, crop), triplets);
  const std::vector<double> after = shares(onPerson.batch(3, triplets, crop), triplets);
  CHECK(*std::min_element(before.begin(), before.end()) < 0.3);  // uniform crops miss the person
  for (int b = 0; b < triplets; ++b) {
    INFO("triplet " << b << ": " << before[b] << " of the crop before, " << after[b] << " after");
    CHECK(after[b] >= 0.3);
    if (before[b] >= 0.3) CHECK(after[b] == before[b]);  // a crop on the person is kept
  }
  // A shard draws the whole batch's triplets; 0 draws the official's.
  const std::vector<double> shard = shares(onPerson.batch(3, triplets, crop, 4, 4), 4);
  CHECK(shard == std::vector<double>(after.begin() + 4, after.begin() + 8));
  onPerson.drawOnPerson(0);
  CHECK(onPerson.batch(3, triplets, crop).input.download() == uniform.batch(3, triplets, crop).input.download());
  CHECK_THROWS_AS(onPerson.drawOnPerson(1.5), UsageError);
}

TEST_CASE("training set: too few frames and frames of another size are refused", "[nn][bad-input]") {
  const SynthFiles files = synthFiles("training_set_bad", 3);
  TensorPool pool(testDevice());
  CHECK_THROWS_AS(TrainingSet(pool, {files.raw[0], files.raw[1]}, {files.target[0], files.target[1]}), UsageError);
  const fs::path small = freshDir("training_set_small") / "frame.npy";
  writeIuvNpy(small, UvMap(32, 32));
  std::vector<fs::path> raw = files.raw;
  raw[2] = small;
  CHECK_THROWS_WITH(TrainingSet(pool, raw, files.target), Catch::Contains("frame.npy"));
}

}  // namespace tuv::test
