// Texture stage: hole filling and the atlas file format.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/texture/render.hpp"
#include "host/texture/texture.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

namespace {
// Push-pull as the textbook writes it, every texel of every level blended the same way: a
// premultiplied pyramid (INTER_AREA) down to one texel, then each level normalised and blended
// with the one above (INTER_LINEAR) by its coverage; measured texels keep their colour.
void fillTileReference(cv::Mat tile) {
  const float measured = 1.0f;  // 255 scaled by 1/255, as fillHoles weighs a measured texel
  cv::Mat premult(tile.size(), CV_32FC4);
  bool any = false;
  for (int y = 0; y < tile.rows; ++y)
    for (int x = 0; x < tile.cols; ++x) {
      const cv::Vec4f t = tile.at<cv::Vec4f>(y, x);
      const float w = t[3] >= 1.0f ? measured : 0.0f;
      any = any || w > 0;
      premult.at<cv::Vec4f>(y, x) = {t[0] * w, t[1] * w, t[2] * w, w};
    }
  if (!any) return;
  std::vector<cv::Mat> pyramid{premult};
  while (pyramid.back().cols > 1 || pyramid.back().rows > 1) {
    const cv::Mat& top = pyramid.back();
    cv::Mat down;
    cv::resize(top, down, cv::Size(std::max(1, (top.cols + 1) / 2), std::max(1, (top.rows + 1) / 2)), 0, 0,
               cv::INTER_AREA);
    pyramid.push_back(down);
  }
  auto blend = [](const cv::Mat& level, const cv::Mat& up) {  // CV_32FC3
    cv::Mat out(level.size(), CV_32FC3);
    for (int y = 0; y < level.rows; ++y)
      for (int x = 0; x < level.cols; ++x) {
        const cv::Vec4f p = level.at<cv::Vec4f>(y, x);
        const float safe = std::max(p[3], 1e-12f), w = std::min(p[3], 1.0f), rest = 1.0f - w;
        for (int c = 0; c < 3; ++c)
          out.at<cv::Vec3f>(y, x)[c] = up.empty() ? p[c] / safe : (p[c] / safe) * w + up.at<cv::Vec3f>(y, x)[c] * rest;
      }
    return out;
  };
  cv::Mat above;
  for (int k = static_cast<int>(pyramid.size()) - 1; k >= 0; --k) {
    cv::Mat up;
    if (!above.empty()) cv::resize(above, up, pyramid[k].size(), 0, 0, cv::INTER_LINEAR);
    above = blend(pyramid[k], k == static_cast<int>(pyramid.size()) - 1 ? cv::Mat() : up);
  }
  for (int y = 0; y < tile.rows; ++y)
    for (int x = 0; x < tile.cols; ++x) {
      cv::Vec4f& t = tile.at<cv::Vec4f>(y, x);
      if (t[3] >= 1.0f) continue;
      const cv::Vec3f c = above.at<cv::Vec3f>(y, x);
      t = {c[0], c[1], c[2], kFilledAlpha};
    }
}
}  // namespace

TEST_CASE("push-pull hole filling fills every hole of a tile from its own texels only", "[texture]") {
  const AtlasLayout atlas = AtlasLayout::densePose(20);
  std::mt19937 rng(20);
  cv::Mat texture(atlas.size(), CV_32FC4, cv::Scalar::all(0));
  // Part 1: random measured texels; part 2: one constant colour, sparsely; part 3: empty.
  cv::Mat t1 = texture(atlas.tileRect(1)), t2 = texture(atlas.tileRect(2));
  for (int k = 0; k < 30; ++k) {
    t1.at<cv::Vec4f>(rng() % 20, rng() % 20) = cv::Vec4f((rng() % 256) / 255.0f, 0.5f, 0.25f, 1.0f);
    t2.at<cv::Vec4f>(rng() % 20, rng() % 20) = cv::Vec4f(0.2f, 0.4f, 0.6f, 1.0f);
  }
  const cv::Mat before = texture.clone();
  fillHoles(texture, atlas);
  for (int p : {1, 2}) {
    const cv::Mat tile = texture(atlas.tileRect(p)), old = before(atlas.tileRect(p));
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 20; ++x) {
        const cv::Vec4f a = tile.at<cv::Vec4f>(y, x), b = old.at<cv::Vec4f>(y, x);
        if (b[3] == 1.0f) {
          REQUIRE(a == b);  // measured texels are untouched
        } else {
          REQUIRE(a[3] == kFilledAlpha);
          if (p == 2) REQUIRE(cv::norm(cv::Vec3f(a[0], a[1], a[2]) - cv::Vec3f(0.2f, 0.4f, 0.6f)) < 1e-5);
        }
      }
  }
  CHECK(cv::countNonZero(texture(atlas.tileRect(3)).reshape(1) != 0) == 0);  // nothing bled into part 3
  CHECK(textureCoverage(texture) == Approx(textureCoverage(before)));        // coverage counts measured texels
}

TEST_CASE("push-pull hole filling gives the textbook push-pull's bits", "[texture]") {
  std::mt19937 rng(21);
  for (const AtlasLayout& atlas :
       {AtlasLayout::densePose(20), AtlasLayout::densePose(37), AtlasLayout::singleChart(1)}) {
    cv::Mat texture(atlas.size(), CV_32FC4, cv::Scalar::all(0));
    // A few measured texels (some tiles none), the holes holding leftovers of all signs.
    for (int y = 0; y < texture.rows; ++y)
      for (int x = 0; x < texture.cols; ++x) {
        const bool measured = rng() % 9 == 0;
        cv::Vec4f& t = texture.at<cv::Vec4f>(y, x);
        for (int c = 0; c < 3; ++c) t[c] = (static_cast<float>(rng() % 2001) - 1000.0f) / 1000.0f;
        t[3] = measured ? 1.0f : (rng() % 3) / 4.0f;
      }
    texture(atlas.tileRect(1)).setTo(cv::Scalar::all(0));  // a tile with nothing to fill from
    cv::Mat expected = texture.clone();
    for (int p = 1; p <= atlas.parts(); ++p) fillTileReference(expected(atlas.tileRect(p)));
    const cv::Mat before = texture.clone();
    fillHoles(texture, atlas);
    INFO("tile " << atlas.tile);
    CHECK(std::memcmp(texture.data, expected.data, texture.total() * texture.elemSize()) == 0);
    if (atlas.parts() < 5) continue;
    // Only some tiles: those as above, the others as they were.
    cv::Mat some = before.clone();
    fillHoles(some, atlas, {2, 5});
    for (int p = 1; p <= atlas.parts(); ++p) {
      const cv::Mat want = (p == 2 || p == 5 ? expected : before)(atlas.tileRect(p)), got = some(atlas.tileRect(p));
      CHECK(cv::norm(want, got, cv::NORM_INF) == 0);
    }
  }
}

TEST_CASE("an atlas PNG round-trips its colours and its hole mask", "[texture]") {
  const fs::path dir = freshDir("atlas_png");
  const AtlasLayout atlas = AtlasLayout::densePose(8);
  std::mt19937 rng(21);
  cv::Mat texture = randomImage(atlas.size(), rng);
  for (int i = 0; i < 200; ++i) texture.at<cv::Vec4f>(rng() % texture.rows, rng() % texture.cols)[3] = 0;
  texture.at<cv::Vec4f>(3, 3)[3] = kFilledAlpha;
  writeTexture(dir / "atlas.png", texture);
  const cv::Mat back = readTexture(dir / "atlas.png");
  REQUIRE(back.size() == texture.size());
  CHECK(cv::norm(back, texture, cv::NORM_INF) <= 0.5 / 255 + 1e-6);
  CHECK(AtlasLayout::fromAtlasSize(back.size(), "atlas.png").tile == 8);
  CHECK(AtlasLayout::fromAtlasSize({32, 32}, "chart.png").parts() == 1);
  CHECK_THROWS_WITH(AtlasLayout::fromAtlasSize({30, 40}, "odd.png"),
                    Catch::Contains("odd.png") && Catch::Contains("4N x 6N"));
  std::ofstream(dir / "bad.png") << "not a png";
  CHECK_THROWS_AS(readTexture(dir / "bad.png"), InputError);
}

TEST_CASE("drivingKeptPixels: the driving video's kept parts, and with the head its hair", "[texture]") {
  cv::Mat driving = cv::Mat::zeros(3, 4, CV_8UC1);
  driving.at<uint8_t>(0, 1) = 23;  // head
  driving.at<uint8_t>(2, 3) = 4;   // a hand
  driving.at<uint8_t>(1, 2) = 2;   // torso: not kept
  const cv::Mat dressed = cv::Mat::zeros(3, 4, CV_8UC1);
  const cv::Mat kept = drivingKeptPixels(driving, dressed, parsePartList("head,hands"));
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) {
      INFO(y << "," << x);
      CHECK((kept.at<uint8_t>(y, x) != 0) == ((y == 0 && x == 1) || (y == 2 && x == 3)));
    }
  cv::Mat small = cv::Mat::zeros(2, 4, CV_8UC1);
  CHECK_THROWS_AS(drivingKeptPixels(small, dressed, {23}), UsageError);
  CHECK_THROWS_AS(drivingKeptPixels(driving, cv::Mat::zeros(3, 4, CV_32FC1), {23}), UsageError);

  // Hair: dressed pixels without a driving part, within one head height (here 4 rows) of the head.
  cv::Mat face = cv::Mat::zeros(24, 9, CV_8UC1);
  face(cv::Rect(3, 6, 3, 4)).setTo(24);  // rows 6-9
  face(cv::Rect(0, 12, 9, 4)).setTo(2);  // the torso below, rows 12-15
  cv::Mat person = cv::Mat::zeros(24, 9, CV_8UC1);
  person(cv::Rect(1, 0, 7, 24)).setTo(5);  // dressed in columns 1-7, background around
  const cv::Mat withHair = drivingKeptPixels(face, person, parsePartList("head"));
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 9; ++x) {
      const double dy = y < 6 ? 6 - y : y > 9 ? y - 9 : 0, dx = x < 3 ? 3 - x : x > 5 ? x - 5 : 0;
      const bool head = face.at<uint8_t>(y, x) == 24;
      const bool hair = face.at<uint8_t>(y, x) == 0 && person.at<uint8_t>(y, x) != 0 && std::hypot(dx, dy) <= 4.0;
      INFO(y << "," << x);
      CHECK((withHair.at<uint8_t>(y, x) != 0) == (head || hair));
    }
  CHECK(withHair.at<uint8_t>(2, 4) != 0);   // above the head: hair
  CHECK(withHair.at<uint8_t>(0, 4) == 0);   // beyond one head height
  CHECK(withHair.at<uint8_t>(8, 0) == 0);   // not dressed: the background stays as rendered
  CHECK(withHair.at<uint8_t>(12, 4) == 0);  // the torso's own pixels are not hair
  CHECK(cv::countNonZero(drivingKeptPixels(face, person, parsePartList("hands"))) == 0);  // no head, no hair
  // A stray head pixel far below (a detector's slip) is kept itself, but grows no hair and does
  // not widen the head's reach.
  face.at<uint8_t>(22, 4) = 23;
  cv::Mat expected = withHair.clone();
  expected.at<uint8_t>(22, 4) = 255;
  CHECK(cv::countNonZero(drivingKeptPixels(face, person, parsePartList("head")) != expected) == 0);
}
