#include "host/extend/extend.hpp"

namespace tuv {

void ExtendParams::declare(ParamTable& t) {
  t.addChoice("layout", singleChart, "densepose (24 parts) or single (SMPL-style UV, one chart, part 1)",
              std::vector<std::pair<std::string, bool>>{{"densepose", false}, {"single", true}})
      .keyedOnlyWhenChanged("densepose");  // new in `tuv run` (2026-12): older run folders keep their keys
  t.add("window", window, "spring window in pixels (the paper's 40 x 40)", Range::between(3, 400));
  t.add("stride", stride, "springs to every stride-th pixel of the window", Range::between(1, 100));
  t.add("max_iterations", maxIterations, "solver iterations per point", Range::between(1, 1000));
  t.add("free_texels", freeTexelRadius,
        "move a point that lands on a used texel to the nearest free one within this radius (0 = off)",
        Range::between(0, 256));
}

}  // namespace tuv
