#pragma once
// A `tuv train` model folder (host/pipeline/train_job.hpp has its layout): model.json, its
// checkpoints, and reading a finished one back (what `tuv infer`, `tuv tryon` load).
#include <vector>

#include <nlohmann/json.hpp>

#include "host/core/files.hpp"
#include "host/networks/generator.hpp"
#include "host/networks/input_map.hpp"
#include "host/networks/trainer.hpp"

namespace tuv {

constexpr const char* kModelFormat = "tuv-temporaluv-generator";
constexpr int kModelVersion = 1;  // model.json's layout; a newer one is refused

fs::path checkpointPath(const fs::path& model, int step);
std::vector<int> checkpointSteps(const fs::path& model);  // the checkpoints' steps, in order
void pruneCheckpoints(const fs::path& model);             // keeps the newest two

nlohmann::json readModelJson(const fs::path& file);  // InputError naming it when unreadable
// A model.json's options as the code behaved before the ones it lacks existed (see
// docs/ARCHITECTURE.md, "Folders made by an older tuv").
void completeOlderOptions(nlohmann::json& options);
// The same command resumes; another one is refused (UsageError naming the first option that
// differs) before anything is written. `have`: the folder's model.json (null when there is none).
void claimModelFolder(const fs::path& model, nlohmann::json have, const nlohmann::json& wanted);

// A model folder's G: the options it was trained with and its weights (InputError naming the
// file when the model is unfinished, corrupt or of another shape).
struct TrainedModel {
  TrainOptions options;  // resolved
  int tile = 0;          // the atlas tile of the T_o it learnt with (0: none)
  int width = 0, height = 0;
  UvInputMap inputMap;  // G's input through it (identity: none)
};
TrainedModel readTrainedModel(const fs::path& model);
void loadGenerator(const fs::path& model, Generator& g);

}  // namespace tuv
