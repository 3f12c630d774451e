#pragma once
// RUN/report/ of `tuv run`, for people: the metrics table with each stage's time, a contact
// sheet per variant (input | rebuilt | UVs as colours | error), the side-by-side video (input |
// raw | final | re-textured) and the optimization's mean loss curve.
#include <vector>

#include "host/pipeline/eval_job.hpp"
#include "host/pipeline/stage.hpp"

namespace tuv {

void writeRunReport(const StageContext& ctx, const std::vector<EvalVariant>& variants, const EvalReport& report,
                    double evalSeconds);

}  // namespace tuv
