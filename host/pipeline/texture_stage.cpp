#include "host/pipeline/texture_stage.hpp"

#include <opencv2/imgproc.hpp>

#include "host/common/errors.hpp"
#include "host/io/frames.hpp"
#include "host/io/image_file.hpp"

namespace tuv {

cv::Mat extractTexture(WarpKernels& warp, const FrameInput& frame, const TextureParams& params) {
  cv::Mat texture = warp.splat(frame.image, frame.uv, params.atlas, params.sampling);
  if (params.fillHoles) fillHoles(texture, params.atlas);
  return texture;
}

namespace {
// Colour (normalised) and coverage of one pyramid level, from premultiplied sums.
struct Level {
  cv::Mat colour;  // CV_32FC3
  cv::Mat weight;  // CV_32FC1 in [0,1]
};

void fillTile(cv::Mat tile) {
  std::vector<cv::Mat> ch;
  cv::split(tile, ch);
  cv::Mat measured = ch[3] >= 1.0f;
  if (cv::countNonZero(measured) == 0) return;  // nothing to fill from
  cv::Mat w;
  measured.convertTo(w, CV_32F, 1.0 / 255.0);
  cv::Mat premult;
  cv::merge(std::vector<cv::Mat>{ch[0].mul(w), ch[1].mul(w), ch[2].mul(w), w}, premult);
  // Push: premultiplied averages down to one texel.
  std::vector<cv::Mat> pyramid{premult};
  while (pyramid.back().cols > 1 || pyramid.back().rows > 1) {
    const cv::Mat& top = pyramid.back();
    cv::Mat down;
    cv::resize(top, down, cv::Size(std::max(1, (top.cols + 1) / 2), std::max(1, (top.rows + 1) / 2)), 0, 0,
               cv::INTER_AREA);
    pyramid.push_back(down);
  }
  // Pull: normalise each level, and let the coarser level show through where coverage is partial.
  auto normalise = [](const cv::Mat& p) {
    std::vector<cv::Mat> c;
    cv::split(p, c);
    cv::Mat safe = cv::max(c[3], 1e-12f);
    Level l;
    cv::merge(std::vector<cv::Mat>{c[0] / safe, c[1] / safe, c[2] / safe}, l.colour);
    l.weight = cv::min(c[3], 1.0f);
    return l;
  };
  Level above = normalise(pyramid.back());
  for (int k = static_cast<int>(pyramid.size()) - 2; k >= 0; --k) {
    Level here = normalise(pyramid[k]);
    cv::Mat up;
    cv::resize(above.colour, up, here.colour.size(), 0, 0, cv::INTER_LINEAR);
    cv::Mat w3;
    cv::merge(std::vector<cv::Mat>{here.weight, here.weight, here.weight}, w3);
    here.colour = here.colour.mul(w3) + up.mul(cv::Scalar::all(1) - w3);
    here.weight = cv::Mat::ones(here.weight.size(), CV_32F);
    above = here;
  }
  // Measured texels keep their colour; holes take the pulled colour.
  std::vector<cv::Mat> filled;
  cv::split(above.colour, filled);
  const cv::Mat hole = ~measured;
  for (int c = 0; c < 3; ++c) filled[c].copyTo(ch[c], hole);
  ch[3].setTo(kFilledAlpha, hole);
  cv::merge(ch, tile);  // tile is a view into the atlas: written in place
}
}  // namespace

void fillHoles(cv::Mat& texture, const AtlasLayout& atlas) {
  for (int p = 1; p <= atlas.parts(); ++p) {
    cv::Mat tile = texture(atlas.tileRect(p));
    cv::Mat filled = tile.clone();
    fillTile(filled);
    filled.copyTo(tile);
  }
}

void writeTexture(const fs::path& path, const cv::Mat& texture) {
  writeImageAtomic(path, toBgra8(texture));  // alpha 1 -> 255, kFilledAlpha -> 128, hole -> 0
}

cv::Mat readTexture(const fs::path& path) {
  const cv::Mat img = readImage(path);
  if (img.depth() != CV_8U || (img.channels() != 3 && img.channels() != 4))
    throw InputError(path.string(), "a texture atlas must be an 8-bit BGR or BGRA image");
  return toFloat4(img);  // alpha / 255: a texel's weight when rendering, 0 = hole
}

double textureCoverage(const cv::Mat& texture) {
  cv::Mat alpha;
  cv::extractChannel(texture, alpha, 3);
  return static_cast<double>(cv::countNonZero(alpha >= 1.0f)) / static_cast<double>(alpha.total());
}

}  // namespace tuv
