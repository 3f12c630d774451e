#include "host/optimize/optimize_params.hpp"

namespace tuv {

void OptimizeParams::declare(ParamTable& t) {
  t.addChoice("method", method, "adam, or gd (plain gradient descent, the paper's)",
              std::vector<std::pair<std::string, Method>>{{"adam", Method::Adam}, {"gd", Method::GradientDescent}});
  t.add("rate", rate, "learning rate (adam: texels per step; gd: per unit of gradient, the paper's 10)",
        {0, 1e6, true});
  t.add("steps", steps, "steps per frame", Range::between(1, 1000000));
  t.add("alpha1", weights.alpha1, "weight of the first-order smoothness term", Range::between(0, 1e9));
  t.add("alpha2", weights.alpha2, "weight of the second-order (Hessian) term", Range::between(0, 1e9));
  t.add("image_weight", weights.image, "weight of the image term (0: smoothness only)", Range::between(0, 1e9));
  t.add("levels", levels, "coarse to fine: first optimise 2x, 4x ... smaller copies (--steps each), 1 = off",
        Range::between(1, 8));
  t.add("tolerance", tolerance,
        "stop a frame early when its loss falls by less than this fraction over --loss-every steps (0 = never)",
        Range::between(0, 1));
  t.add("loss_every", lossEvery, "record the loss every this many steps", Range::between(1, 1000000));
}

}  // namespace tuv
