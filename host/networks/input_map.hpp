#pragma once
// The raw U, V's systematic relation to the target (not in the official; `tuv train --input-map`):
// per body part, a polynomial of degree d in the raw (u, v), fitted by least squares to the
// target's (u, v) on the training frames where the raw part is the target's. G then sees the raw
// parts with the mapped U, V, and its U, V output adds to those. DensePose's U, V and the
// relocated P^f's differ by a smooth warp of each part (T_o's texels are not DensePose's): on
// `tuv synth`'s skirt, frames 48-71, the cubic fitted on 0-47 takes the raw U, V from 9.2 to 5.5
// texels of P^f's (median where the raw part is P^f's). G trained from it with the default losses
// moves away from it again (docs/RESULTS.md, "What the cpu preset learns: the synthetic sequence", "Where G's error
// lies").
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/core/files.hpp"
#include "host/core/uvmap.hpp"

namespace tuv {

struct UvInputMap {
  static constexpr int kMaxDegree = 5;
  int degree = 0;  // 0: none (every part as it is)
  // Per part 1..24 (index part - 1): the u polynomial's coefficients, then v's, each over the
  // terms u^a v^b (a = 0..degree, b = 0..degree - a, in that order); empty: that part as it is.
  std::vector<std::vector<double>> coefficients;

  static constexpr int terms(int degree) { return (degree + 1) * (degree + 2) / 2; }
  // The least-squares fit on raw[i] against target[i] (IUV files, readIuv; of one size each pair),
  // over the pixels where both have the same body part; a part with fewer than 10 pixels a
  // coefficient stays as it is. Degree 0: no map (nothing read).
  static UvInputMap fit(const std::vector<fs::path>& raw, const std::vector<fs::path>& target, int degree);

  bool identity() const { return degree == 0; }
  cv::Vec2f at(int part, cv::Vec2f uv) const;  // the mapped U, V, clamped to [0, 1]
  UvMap apply(const UvMap& raw) const;         // raw with its U, V mapped (raw itself, shared, when identity())

  // {"degree": d, "coefficients": [[...] x 24]}; fromJson: InputError naming `where` for anything else.
  nlohmann::json toJson() const;
  static UvInputMap fromJson(const nlohmann::json& j, const std::string& where);
};

}  // namespace tuv
