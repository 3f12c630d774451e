// Texture stage: hole filling and the atlas file format.
#include <catch2/catch.hpp>

#include <fstream>

#include "host/core/errors.hpp"
#include "host/texture/texture.hpp"
#include "tests/helpers.hpp"

using namespace tuv;
using namespace tuv::test;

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
