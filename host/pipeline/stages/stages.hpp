#pragma once
// One factory per stage of `tuv run` (host/pipeline/stage.hpp), each in its own file here.
#include <memory>

#include "host/pipeline/stage.hpp"

namespace tuv {

std::unique_ptr<Stage> makeSynthStage();
std::unique_ptr<Stage> makeImportStage();
std::unique_ptr<Stage> makeMasksStage();
std::unique_ptr<Stage> makeExtendStage();
std::unique_ptr<Stage> makeOptimizeStage();
std::unique_ptr<Stage> makeRelocateStage();
std::unique_ptr<Stage> makeTrainStage();
std::unique_ptr<Stage> makeInferStage();
std::unique_ptr<Stage> makeRenderStage();
std::unique_ptr<Stage> makeEvalStage();

}  // namespace tuv
