#include "host/pipeline/run_config.hpp"

#include <fstream>

#include "host/core/atlas_params.hpp"
#include "host/core/errors.hpp"
#include "host/io/video_file.hpp"

namespace tuv {

void RunConfig::declare(ParamTable& t) {
  t.section("input");
  t.add("frames", frames, "folder of frames (natural order), a video, or one image");
  t.add("iuv", iuv, "raw IUV maps (DensePose PNG or .npy), paired with the frames by name");
  t.add("densepose", densepose,
        "instead of input.iuv: a detectron2 DensePose dump (apply_net.py dump), imported into RUN/import/ "
        "(`tuv import densepose`)");
  masks.declare(t);
  t.add("synth", synth, "generate the input with `tuv synth` (the synth.* keys) instead");
  synthParams.declare(t.section("synth"));
  declareTile(t.section(""), tile);
  densePoseImport.declare(t.section("import"));
  extend.declare(t.section("extend"));
  optimize.declare(t.section("optimize"));
  relocate.declare(t.section("relocate"));
  t.section("train").add("enabled", trainEnabled, "train the generator on the run after relocate (`tuv train`)");
  train.declare(t);
  t.section("infer").add("enabled", inferEnabled, "P^g for every frame from its raw IUV (`tuv infer`; needs train)");
  infer.declare(t);
  t.section("report");
  t.add("retexture", retexture, "atlas for the re-textured video (default: a generated grid)");
  t.add("lpips", lpips, "LPIPS model (ONNX) for LPIPS and tLP");
  declareFps(t, fps);
}

namespace {
// A path the config names, which must be what `is` says (UsageError naming the key). The
// error_code forms: a name the system refuses (a part over 255 bytes) is then "no such file"
// too, where the throwing forms would escape as a std::filesystem_error.
void requirePath(const char* key, const fs::path& path, bool (*is)(const fs::path&, std::error_code&),
                 const char* what) {
  std::error_code ec;
  if (path.empty() || is(path, ec)) return;
  throw UsageError(std::string(key) + ": " + path.string() + ": no such " + what +
                   (ec ? " (" + ec.message() + ")" : std::string()));
}

// The input: a generated sequence, or frames + raw IUV (or a dump), each of them there.
void validateInput(const RunConfig& c) {
  if (c.synth) {
    if (!c.frames.empty() || !c.iuv.empty() || !c.densepose.empty())
      throw UsageError("input.synth generates the input: input.frames, input.iuv and input.densepose must be empty");
    return;
  }
  if (!c.iuv.empty() && !c.densepose.empty())
    throw UsageError("input.iuv and input.densepose both given: the raw IUV comes from one of them");
  if (c.frames.empty() || (c.iuv.empty() && c.densepose.empty()))
    throw UsageError(
        "no input: give input.frames and input.iuv (--frames, --iuv) or input.densepose (--densepose), or "
        "input.synth (--synth)");
  for (const auto& [key, path] :
       {std::pair{"input.frames", c.frames}, std::pair{"input.iuv", c.iuv}, std::pair{"input.densepose", c.densepose}})
    requirePath(key, path, fs::exists, "file or folder");
  requirePath("input.masks", c.masks.folder, fs::is_directory, "folder");
}
}  // namespace

void RunConfig::validate() const {
  validateOptions(*this);
  if (inferEnabled && !trainEnabled) throw UsageError("infer.enabled needs train.enabled (the model it runs)");
  // What the train stage would refuse of its options alone (an even kernel, a crop too small for the
  // discriminators), refused before any stage starts: `tuv cluster submit` then writes no jobs that
  // fail, and `tuv run` clears nothing.
  if (trainEnabled) train.options.resolved();
  for (const auto& [key, path] : {std::pair{"report.retexture", retexture}, std::pair{"report.lpips", lpips}})
    requirePath(key, path, fs::is_regular_file, "file");
  validateInput(*this);
  refuseOutputsOverInputs({{"the run folder", out}}, {{"input.frames", frames},
                                                      {"input.iuv", iuv},
                                                      {"input.densepose", densepose},
                                                      {"input.masks", masks.folder},
                                                      {"report.retexture", retexture},
                                                      {"report.lpips", lpips}});
}

namespace {
// Sets the keys of one JSON object (a section, or the whole config) from `j`.
void assignObject(const nlohmann::json& j, const std::string& prefix, const ParamTable& table, const fs::path& file) {
  const std::string where = "config " + file.string() + ":";
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (const Param* p = table.find(key)) {
      p->assign(it.value(), where + " " + key, file.parent_path());
      continue;
    }
    bool section = false;
    for (const Param& p : table.params()) section = section || p.key().rfind(key + ".", 0) == 0;
    if (!section) throw UsageError(where + " unknown key '" + key + "'");
    if (!it.value().is_object()) throw UsageError(where + " '" + key + "' must be an object");
    assignObject(it.value(), key, table, file);
  }
}
}  // namespace

void loadRunConfig(const fs::path& file, RunConfig& config) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(readFile(file));
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for 1e999
    throw UsageError("config " + file.string() + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw UsageError("config " + file.string() + ": expected a JSON object");
  ParamTable table;
  config.declare(table);
  assignObject(j, "", table, file);
}

void setRunConfigValue(const std::string& assignment, RunConfig& config) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos) throw UsageError("--set " + assignment + ": expected KEY=VALUE");
  const std::string key = assignment.substr(0, eq);
  ParamTable table;
  config.declare(table);
  const Param* p = table.find(key);
  if (!p) throw UsageError("--set: unknown key '" + key + "' (tuv run --help lists them)");
  p->assignText(assignment.substr(eq + 1), "--set " + key);
}

std::string runConfigReference() {
  RunConfig config;
  ParamTable table;
  config.declare(table);
  return table.reference();
}

void writeRunInput(const fs::path& run, const RunInput& input) {
  const nlohmann::json j{{"frames", absoluteNormal(input.frames).string()},
                         {"iuv", absoluteNormal(input.iuv).string()},
                         {"masks", valuesOf(input.masks)}};
  writeFileAtomic(run / "run.json", j.dump(2) + "\n");
}

RunInput readRunInput(const fs::path& run) {
  const fs::path file = run / "run.json";
  if (!fs::exists(run)) throw InputError(run.string(), "no such run folder");
  if (!fs::exists(file))
    throw InputError(file.string(), "missing (a run made by an older tuv?): give the run's --frames and --iuv");
  RunInput in;
  try {
    std::ifstream s(file);
    const nlohmann::json j = nlohmann::json::parse(s);
    in.frames = j.at("frames").get<std::string>();
    in.iuv = j.at("iuv").get<std::string>();
    assignValues(in.masks, j.at("masks"), file.string());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string(), std::string("not a run input record: ") + e.what());
  }
  return in;
}

}  // namespace tuv
