#include "host/pipeline/stage.hpp"

#include "host/pipeline/stages/stages.hpp"

namespace tuv {

std::vector<std::unique_ptr<Stage>> makeStages() {
  std::vector<std::unique_ptr<Stage>> stages;
  stages.push_back(makeSynthStage());
  stages.push_back(makeImportStage());
  stages.push_back(makeMasksStage());
  stages.push_back(makeExtendStage());
  stages.push_back(makeOptimizeStage());
  stages.push_back(makeRelocateStage());
  stages.push_back(makeTrainStage());
  stages.push_back(makeInferStage());
  stages.push_back(makeRenderStage());
  stages.push_back(makeEvalStage());
  return stages;
}

StageState readStageState(const fs::path& dir) {
  StageState s;
  std::error_code ec;
  if (!fs::exists(dir / "stage.json", ec)) return s;
  try {
    const nlohmann::json j = nlohmann::json::parse(readFile(dir / "stage.json"));
    s.key = j.at("key");
    s.complete = j.at("complete");
    s.seconds = j.value("seconds", 0.0);
  } catch (const std::exception&) {
    s = {};  // unreadable: redo the stage
  }
  return s;
}

void writeStageState(const fs::path& dir, const StageState& s, const nlohmann::json& parameters) {
  const nlohmann::json j{{"key", s.key}, {"complete", s.complete}, {"seconds", s.seconds}, {"parameters", parameters}};
  writeFileAtomic(dir / "stage.json", j.dump(2) + "\n");
}

}  // namespace tuv
