#pragma once
// The parameters of person-mask estimation (`--background estimate`, host/masks/): declared
// once here, below the layers that read them (MaskOptions in host/io carries them to the jobs).
#include "host/core/params.hpp"

namespace tuv {

struct PersonMaskParams {
  // A pixel whose colour is within this of the clip's background model (largest channel
  // difference, 0..255) is background. The background model's own noise is a few levels on
  // clean video, ~10 on compressed footage; a person's colours are further than that.
  double threshold = 20;
  // How far beyond the DensePose support the person may reach (skirts, hair, loose sleeves), as
  // a fraction of the support's height. Nothing further away is taken for the person.
  double reach = 0.15;
  // The graph cut's edge weight: higher follows colour edges less and gives smoother outlines.
  double smoothness = 2;

  void declare(ParamTable& table) {
    table.add("mask_threshold", threshold,
              "--background estimate: colour distance (0..255) from the background model above which a pixel is "
              "the person's",
              Range::between(1, 255));
    table.add("mask_reach", reach,
              "--background estimate: how far the person reaches beyond the DensePose support (skirts, hair), "
              "as a fraction of the support's height",
              Range::between(0, 1));
    table.add("mask_smoothness", smoothness, "--background estimate: weight of the outline's smoothness term",
              Range::between(0, 100));
  }
};

}  // namespace tuv
