#include "host/pipeline/model_folder.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>

#include "host/core/errors.hpp"
#include "host/nn/checkpoint.hpp"

namespace tuv {

namespace {
constexpr int kKeepCheckpoints = 2;
}  // namespace

fs::path checkpointPath(const fs::path& model, int step) {
  char name[64];
  std::snprintf(name, sizeof name, "step-%08d.safetensors", step);
  return model / "checkpoints" / name;
}

std::vector<int> checkpointSteps(const fs::path& model) {
  std::vector<int> steps;
  if (!fs::exists(model / "checkpoints")) return steps;
  for (const auto& e : fs::directory_iterator(model / "checkpoints")) {
    int step = 0;
    const std::string name = e.path().filename().string();
    if (std::sscanf(name.c_str(), "step-%d.safetensors", &step) == 1 && name == checkpointPath(model, step).filename())
      steps.push_back(step);
  }
  std::sort(steps.begin(), steps.end());
  return steps;
}

void pruneCheckpoints(const fs::path& model) {
  std::vector<int> steps = checkpointSteps(model);
  for (size_t i = 0; i + kKeepCheckpoints < steps.size(); ++i) fs::remove(checkpointPath(model, steps[i]));
}

nlohmann::json readModelJson(const fs::path& file) {
  try {
    std::ifstream s(file);
    return nlohmann::json::parse(s);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string(), std::string("unreadable: ") + e.what());
  }
}

// A model.json's options as the code behaved before the ones it lacks existed: those whose
// default changed what training does at their value before them (2026-12-16 to 12-24); any
// other at its resolved default, which is what the code did before it.
void completeOlderOptions(nlohmann::json& options) {
  if (!options.is_object()) return;  // assignValues names the file
  static const nlohmann::json before = [] {
    nlohmann::json b{{"identity_start", false}, {"foreground_uv_loss", false}, {"decay_from", 1.0},
                     {"part_skip", 0.0},        {"crop_person", 0.0},          {"context", 0},
                     {"uv_base", "frame"},      {"temporal_l2_of", "error"}};
    for (const auto& [flag, value] : LossWeights::olderValues()) b[flag] = value;  // the loss terms' own
    return b;
  }();
  TrainOptions defaults;
  if (options.contains("preset") && options["preset"].is_string()) defaults.preset = options["preset"];
  const nlohmann::json resolved = valuesOf(defaults.resolved());  // items() does not keep a temporary alive
  for (const nlohmann::json* values : {&before, &resolved})
    for (const auto& [key, value] : values->items())
      if (!options.contains(key)) options[key] = value;
}

// The same command resumes (a folder from before an option, trained as that option's value
// then, too); another one is refused before anything is written. `have`: the folder's
// model.json (null when there is none).
void claimModelFolder(const fs::path& model, nlohmann::json have, const nlohmann::json& wanted) {
  if (have.is_null()) return;
  if (have.contains("options")) completeOlderOptions(have["options"]);
  if (have == wanted) return;
  std::string why = "other settings";
  for (const auto& [key, value] : wanted.items()) {
    if (!have.contains(key)) continue;
    if (key == "options") {
      for (const auto& [k, v] : value.items())
        if (have[key].value(k, nlohmann::json()) != v) {
          std::string flag = k;  // the key as the command line spells it
          std::replace(flag.begin(), flag.end(), '_', '-');
          why = "--" + flag + " " + have[key].value(k, nlohmann::json()).dump() + ", not " + v.dump();
          break;
        }
    } else if (have[key] != value) {
      why = key + " " + have[key].dump().substr(0, 60) + ", not " + value.dump().substr(0, 60);
    }
    if (why != "other settings") break;
  }
  throw UsageError(model.string() + " holds a model trained with " + why +
                   "; give another --out, or remove it to start again");
}

TrainedModel readTrainedModel(const fs::path& model) {
  const fs::path file = model / "model.json";
  if (!fs::exists(model)) throw InputError(model.string(), "no such model folder");
  if (!fs::exists(file)) throw InputError(file.string(), "missing: not a `tuv train` model folder");
  TrainedModel m;
  const nlohmann::json j = readModelJson(file);
  try {
    if (j.value("format", "") != kModelFormat) throw InputError(file.string(), "not a `tuv train` model");
    const int version = j.at("version").get<int>();  // before the options: a newer one may have others
    if (version != kModelVersion)
      throw InputError(file.string(), "version " + std::to_string(version) + ": this tuv reads version " +
                                          std::to_string(kModelVersion) + " model folders");
    nlohmann::json options = j.at("options");
    completeOlderOptions(options);
    assignValues(m.options, options, file.string());
    m.options = m.options.resolved();
    m.tile = j.at("tile").get<int>();
    m.width = j.at("width").get<int>();
    m.height = j.at("height").get<int>();
    // The sizes model.json records, as any frame and atlas the pipeline takes them.
    if (m.width < 1 || m.height < 1 || m.width > 65536 || m.height > 65536 || m.tile < 8 || m.tile > 2048)
      throw InputError(file.string(), "width " + std::to_string(m.width) + ", height " + std::to_string(m.height) +
                                          ", tile " + std::to_string(m.tile) +
                                          ": frames of 1..65536 pixels and tiles of 8..2048 texels expected");
    if (j.contains("input_map")) m.inputMap = UvInputMap::fromJson(j["input_map"], file.string());
    if (m.inputMap.degree != m.options.inputMap)
      throw InputError(file.string(), "input_map: degree " + std::to_string(m.inputMap.degree) + ", its options' " +
                                          std::to_string(m.options.inputMap));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string(), std::string("unreadable: ") + e.what());
  }
  if (!fs::exists(model / "generator.safetensors"))
    throw InputError((model / "generator.safetensors").string(),
                     "missing: training has not finished (run the same `tuv train` again to resume it)");
  return m;
}

namespace {
// Refuses a model.json whose options were edited after its generator was trained: the weights
// keep the model.json they were written with. Options an older model.json lacks are not compared.
void checkTrainedWith(const fs::path& model, const Checkpoint& c) {
  const auto written = c.metadata.find("model");
  if (written == c.metadata.end()) return;  // a generator from before the metadata
  const nlohmann::json then = nlohmann::json::parse(written->second, nullptr, false);
  const fs::path file = model / "model.json";
  const nlohmann::json now = readModelJson(file);
  if (!then.is_object() || !then.contains("options") || !now.contains("options")) return;
  for (auto it = now["options"].begin(); it != now["options"].end(); ++it)
    if (then["options"].contains(it.key()) && then["options"][it.key()] != it.value())
      throw InputError(file.string(), "option " + it.key() + " is " + it.value().dump() + ", but " +
                                          "generator.safetensors was trained with " + then["options"][it.key()].dump() +
                                          ": put it back, or train again");
}
}  // namespace

void loadGenerator(const fs::path& model, Generator& g) {
  const fs::path file = model / "generator.safetensors";
  const Checkpoint c = readCheckpoint(file);
  checkTrainedWith(model, c);
  checkCheckpointShapes(file, c, weightShapes(g));
  loadWeights(g, c, file);
}

}  // namespace tuv
