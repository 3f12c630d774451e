#include "host/pipeline/run_pipeline.hpp"

#include <chrono>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <variant>

#include <opencv2/imgproc.hpp>

#include "host/core/errors.hpp"
#include "host/io/image_file.hpp"
#include "host/io/iuv_io.hpp"
#include "host/pipeline/eval_job.hpp"
#include "host/pipeline/render_job.hpp"
#include "host/pipeline/texture_job.hpp"
#include "host/pipeline/optimize_job.hpp"
#include "host/pipeline/relocate_job.hpp"
#include "host/texture/render.hpp"
#include "host/pipeline/synth_job.hpp"
#include "host/texture/texture.hpp"
#include "host/viz/colours.hpp"
#include "host/viz/grid_atlas.hpp"
#include "host/viz/panels.hpp"

namespace tuv {

namespace {
// ------------------------------------------------------------------ config keys
using Target = std::variant<std::string*, fs::path*, int*, double*, bool*, uint64_t*>;
struct Field {
  std::string key;
  Target target;
  std::string help;
};

std::vector<Field> fieldsOf(RunConfig& c) {
  return {
      {"input.frames", &c.frames, "folder of frames (natural order), a video, or one image"},
      {"input.iuv", &c.iuv, "raw IUV maps (DensePose PNG or .npy), paired with the frames by name"},
      {"input.masks", &c.masks, "folder of masks (nonzero = person); default: from --background"},
      {"input.background", &c.background, "auto | alpha | white | black | none: how masks are found"},
      {"input.black_is_background", &c.blackIsBackground, "pure black pixels are background too"},
      {"input.synth", &c.synth, "generate the input with `tuv synth` (the synth.* keys) instead"},
      {"synth.frames", &c.synthParams.frames, "frames to generate"},
      {"synth.width", &c.synthParams.width, "frame width"},
      {"synth.height", &c.synthParams.height, "frame height"},
      {"synth.seed", &c.synthParams.seed, "random seed"},
      {"synth.garment", &c.synthParams.garment, "skirt | dress | trousers | none"},
      {"synth.motion", &c.synthParams.motion, "small | large"},
      {"synth.noise", &c.synthParams.noise, "scale of the raw IUV's defects"},
      {"tile", &c.tile, "atlas tile size N"},
      {"extend.window", &c.extend.window, "spring window, pixels"},
      {"extend.stride", &c.extend.stride, "springs to every stride-th pixel of the window"},
      {"extend.max_iterations", &c.extend.maxIterations, "solver iterations per point"},
      {"extend.free_texels", &c.extend.freeTexelRadius, "free-texel placement radius (0 = off)"},
      {"extend.black_raw_is_spill", &c.blackRawIsSpill, "raw UVs on pure black pixels are spill"},
      {"optimize.method", &c.optimize.method, "adam | gd"},
      {"optimize.rate", &c.optimize.rate, "learning rate"},
      {"optimize.steps", &c.optimize.steps, "steps per frame"},
      {"optimize.alpha1", &c.optimize.weights.alpha1, "first-order smoothness weight"},
      {"optimize.alpha2", &c.optimize.weights.alpha2, "second-order smoothness weight"},
      {"optimize.image_weight", &c.optimize.weights.image, "image term weight"},
      {"optimize.levels", &c.optimize.levels, "coarse-to-fine levels (1 = off)"},
      {"optimize.tolerance", &c.optimize.tolerance, "early stop when the loss falls by less than this fraction"},
      {"optimize.loss_every", &c.optimize.lossEvery, "record the loss every this many steps"},
      {"relocate.flow", &c.flow, "farneback | dis"},
      {"relocate.reference", &c.reference, "frame (index or name) whose texture becomes T_o"},
      {"relocate.colour_threshold", &c.relocate.colourThreshold, "colour check, torso/head/arms (0..255)"},
      {"relocate.leg_threshold", &c.relocate.legThreshold, "colour check, legs"},
      {"relocate.reference_check", &c.relocate.referenceCheck, "chained texels also checked against T_o (x threshold)"},
      {"relocate.smoothing", &c.relocate.smoothing, "Gaussian sigma (pixels) over the final correspondences"},
      {"relocate.flow_smoothing", &c.relocate.flowSmoothing, "Gaussian sigma (pixels) over each tile's flow"},
      {"relocate.margin", &c.relocate.margin, "texels around a tile's used region the flow sees"},
      {"relocate.patch", &c.relocate.match.patchRadius, "patch radius (pixels)"},
      {"relocate.search", &c.relocate.match.searchRadius, "first random-search radius (texels)"},
      {"relocate.iterations", &c.relocate.match.iterations, "patch-matching sweeps"},
      {"relocate.match_prior", &c.relocate.match.priorWeight, "pull towards the predicted position"},
      {"relocate.independent", &c.independent, "every frame against the reference frame's texture alone"},
      {"relocate.chain", &c.chain, "chain through the neighbouring frame"},
      {"relocate.fill", &c.fill, "fill T_o's holes from the other frames"},
      {"report.retexture", &c.retexture, "atlas for the re-textured video (default: a generated grid)"},
      {"report.lpips", &c.lpips, "LPIPS model (ONNX) for LPIPS and tLP"},
      {"report.fps", &c.fps, "frame rate of the videos"},
  };
}

std::string kindName(const Target& t) {
  switch (t.index()) {
    case 0: return "a string";
    case 1: return "a path (string)";
    case 2: return "an integer";
    case 3: return "a number";
    case 4: return "true or false";
    default: return "a non-negative integer";
  }
}

nlohmann::json valueOf(const Target& t) {
  return std::visit(
      [](auto* p) -> nlohmann::json {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, fs::path>) return p->string();
        else return *p;
      },
      t);
}

// Sets a field from JSON; false on a type mismatch.
bool assign(const Target& t, const nlohmann::json& v, const fs::path& base) {
  switch (t.index()) {
    case 0:
      if (!v.is_string()) return false;
      *std::get<0>(t) = v.get<std::string>();
      return true;
    case 1: {
      if (!v.is_string()) return false;
      const fs::path p = v.get<std::string>();
      *std::get<1>(t) = p.empty() || p.is_absolute() || base.empty() ? p : base / p;
      return true;
    }
    case 2:
      if (!v.is_number_integer()) return false;
      *std::get<2>(t) = v.get<int>();
      return true;
    case 3:
      if (!v.is_number()) return false;
      *std::get<3>(t) = v.get<double>();
      return true;
    case 4:
      if (!v.is_boolean()) return false;
      *std::get<4>(t) = v.get<bool>();
      return true;
    default:
      if (!v.is_number_unsigned()) return false;
      *std::get<5>(t) = v.get<uint64_t>();
      return true;
  }
}

void walk(const nlohmann::json& j, const std::string& prefix, std::vector<Field>& fields, const fs::path& file) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    auto f = std::find_if(fields.begin(), fields.end(), [&](const Field& x) { return x.key == key; });
    if (f == fields.end()) {
      const bool section = std::any_of(fields.begin(), fields.end(),
                                       [&](const Field& x) { return x.key.rfind(key + ".", 0) == 0; });
      if (section && it.value().is_object()) {
        walk(it.value(), key, fields, file);
        continue;
      }
      throw UsageError("config " + file.string() + ": " +
                       (section ? "'" + key + "' must be an object" : "unknown key '" + key + "'"));
    }
    if (!assign(f->target, it.value(), file.parent_path()))
      throw UsageError("config " + file.string() + ": '" + key + "' must be " + kindName(f->target) + ", not " +
                       it.value().dump());
  }
}

// ------------------------------------------------------------------ stage keys
// What a file or folder is, for a key: names, sizes and modification times.
std::string fingerprint(const fs::path& p) {
  std::ostringstream s;
  std::error_code ec;
  auto one = [&](const fs::path& f) {
    s << f.filename().string() << ':' << fs::file_size(f, ec) << ':'
      << fs::last_write_time(f, ec).time_since_epoch().count() << ';';
  };
  if (fs::is_directory(p, ec)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(p, ec))
      if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) one(f);
  } else if (!p.empty()) {
    one(p);
  }
  return s.str();
}

// The config keys a stage's results depend on (besides the stage before it).
std::vector<std::string> keysOf(const std::string& stage) {
  if (stage == "synth") return {"synth.", "tile"};
  if (stage == "extend") return {"input.", "tile", "extend."};
  if (stage == "optimize") return {"optimize."};
  if (stage == "relocate") return {"relocate."};
  if (stage == "render") return {"report.retexture", "report.fps"};
  return {"report."};
}

// Bumped when a stage's algorithm changes its outputs for the same parameters, so that runs
// made by an older tuv redo that stage (and the later ones) instead of keeping stale results.
int stageVersion(const std::string& stage) {
  if (stage == "eval") return 2;  // 2: T-diff leaves out texels the earlier frame did not see
  return 1;
}

struct StageState {
  std::string key;
  bool complete = false;
  double seconds = 0;
};
StageState readState(const fs::path& dir) {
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
void writeState(const fs::path& dir, const StageState& s, const nlohmann::json& params) {
  writeFileAtomic(dir / "stage.json",
                  nlohmann::json{{"key", s.key}, {"complete", s.complete}, {"seconds", s.seconds}, {"parameters", params}}
                          .dump(2) +
                      "\n");
}

std::string fmtSeconds(double s) {
  if (s < 0) return "not finished";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", s);
  return buf;
}

double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The mean loss curve over a folder of per-frame loss CSVs (step,total,image,first,second). A
// frame that stopped early (--tolerance) counts with its last value at the later steps, so
// every point averages every frame.
std::vector<LossRecord> meanLossCurve(const fs::path& folder) {
  std::vector<std::map<int, ObjectiveValue>> curves;
  std::set<int> steps;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    if (e.path().extension() != ".csv") continue;
    std::istringstream in(readFile(e.path()));
    std::string line;
    std::getline(in, line);  // header
    std::map<int, ObjectiveValue> curve;
    while (std::getline(in, line)) {
      int step = 0;
      double total = 0;
      ObjectiveValue v;
      if (std::sscanf(line.c_str(), "%d,%lf,%lf,%lf,%lf", &step, &total, &v.image, &v.first, &v.second) != 5) continue;
      curve[step] = v;
      steps.insert(step);
    }
    if (!curve.empty()) curves.push_back(curve);
  }
  std::vector<LossRecord> mean;
  for (int step : steps) {
    ObjectiveValue sum;
    for (const auto& c : curves) {
      auto it = c.upper_bound(step);  // the last record at or before `step`
      const ObjectiveValue& v = it == c.begin() ? c.begin()->second : std::prev(it)->second;
      sum.image += v.image / curves.size(), sum.first += v.first / curves.size(), sum.second += v.second / curves.size();
    }
    mean.push_back({step, sum});
  }
  return mean;
}

// RUN/report/: the table with each stage's time, a contact sheet per variant, the side-by-side
// video, the optimization's mean loss curve.
void writeRunReport(const RunConfig& cfg, const fs::path& framesPath, const MaskOptions& masks,
                    const EvalReport& report, double evalSeconds) {
  const fs::path dir = cfg.out / "report";
  makeOutputFolder(dir);
  std::ostringstream md;
  md << "# TemporalUV run: " << cfg.out.string() << "\n\n" << evalMarkdown(report) << "\n";
  md << "| stage | time (s, when last computed) |\n|---|---|\n";
  for (const auto& s : runStages()) {
    const StageState st = readState(cfg.out / s);
    if (s == "eval") md << "| eval | " << fmtSeconds(evalSeconds) << " (the metrics; the report comes after) |\n";
    else if (!st.key.empty()) md << "| " << s << " | " << fmtSeconds(st.complete ? st.seconds : -1) << " |\n";
  }
  md << "\nContact sheets: contact_<variant>.png (input | rebuilt | UVs as colours | error x4). "
        "side_by_side.mp4: input | raw | final (from T_o) | re-textured. loss.png: mean loss of the "
        "optimization over the frames.\n";
  writeFileAtomic(dir / "metrics.md", md.str());
  writeFileAtomic(dir / "metrics.json", readFile(cfg.out / "eval" / "eval.json"));

  const FrameSequence frames = FrameSequence::open(framesPath);
  const size_t n = frames.size();
  for (const auto& m : report.rows) {
    fs::path iuv;
    if (m.name == "true") iuv = cfg.out / "synth" / "gt" / "iuv";
    else if (m.name == "raw") iuv = cfg.synth ? cfg.out / "synth" / "iuv" : cfg.iuv;
    else iuv = cfg.out / (m.name == "extended" ? "extend" : m.name == "optimized" ? "optimize" : "relocate");
    const std::vector<fs::path> files = pairIuvFiles(frames.names(), iuv);
    std::vector<cv::Mat> rows;
    for (size_t i : contactFrames(n)) {
      const cv::Mat image8 = frames.read(i);
      const cv::Mat mask = computeMask(image8, frames.name(i), frames.source(i), masks);
      const cv::Mat input = toBgr8(toFloat4(image8));
      const cv::Mat rebuilt = readImage(cfg.out / "eval" / m.name / "render" / (frames.name(i) + ".png"));
      UvMap uv = readIuv(files[i]);
      uv.keepInside(mask);
      rows.push_back(panelRow({{input, "input " + frames.name(i)}, {rebuilt, m.name + " rebuilt"},
                               {iuvColours(uv), "UVs"}, {errorColours(rebuilt, input), "error x4"}}));
    }
    cv::Mat sheet;
    cv::vconcat(rows, sheet);
    writeImageAtomic(dir / ("contact_" + m.name + ".png"), sheet);
  }

  // input | raw | final | re-textured
  SideBySideVideo video(dir / "side_by_side.mp4", cfg.fps);
  for (size_t i = 0; i < n; ++i) {
    const std::string name = frames.name(i) + ".png";
    video.write({{toBgr8(toFloat4(frames.read(i))), "input " + frames.name(i)},
                 {readImage(cfg.out / "eval" / "raw" / "render" / name), "raw"},
                 {readImage(cfg.out / "render" / "final_frames" / name), "final (T_o)"},
                 {readImage(cfg.out / "render" / "retextured_frames" / name), "re-textured"}});
  }
  video.finish();
  const std::vector<LossRecord> curve = meanLossCurve(cfg.out / "optimize" / "loss");
  writeImageAtomic(dir / "loss.png", plotLossCurve(curve, "optimize: mean loss over " + std::to_string(n) + " frames"));
}
}  // namespace

std::string runConfigReference() {
  RunConfig c;
  std::ostringstream s;
  for (const Field& f : fieldsOf(c)) {
    const std::string v = valueOf(f.target).dump();
    s << "  " << f.key << std::string(f.key.size() < 28 ? 28 - f.key.size() : 1, ' ') << kindName(f.target)
      << ", default " << v << ": " << f.help << "\n";
  }
  return s.str();
}

void loadRunConfig(const fs::path& file, RunConfig& config) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(readFile(file));
  } catch (const nlohmann::json::parse_error& e) {
    throw UsageError("config " + file.string() + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw UsageError("config " + file.string() + ": expected a JSON object");
  std::vector<Field> fields = fieldsOf(config);
  walk(j, "", fields, file);
}

void setRunConfigValue(const std::string& assignment, RunConfig& config) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos) throw UsageError("--set " + assignment + ": expected KEY=VALUE");
  const std::string key = assignment.substr(0, eq), value = assignment.substr(eq + 1);
  std::vector<Field> fields = fieldsOf(config);
  auto f = std::find_if(fields.begin(), fields.end(), [&](const Field& x) { return x.key == key; });
  if (f == fields.end()) throw UsageError("--set: unknown key '" + key + "' (tuv run --help lists them)");
  nlohmann::json v;
  if (f->target.index() <= 1) {
    v = value;
  } else {
    try {
      v = nlohmann::json::parse(value);
    } catch (const nlohmann::json::exception&) {
      throw UsageError("--set " + key + ": '" + value + "' is not " + kindName(f->target));
    }
  }
  if (!assign(f->target, v, {})) throw UsageError("--set " + key + ": '" + value + "' is not " + kindName(f->target));
}

const std::vector<std::string>& runStages() {
  static const std::vector<std::string> stages{"synth", "extend", "optimize", "relocate", "render", "eval"};
  return stages;
}

RunResult runPipeline(const RunConfig& cfgIn, const std::string& from, const std::string& until) {
  RunConfig cfg = cfgIn;
  // ---- everything checked before anything starts
  if (cfg.out.empty()) throw UsageError("no run folder: give --out");
  const auto& all = runStages();
  auto indexOf = [&](const std::string& s, const char* flag) {
    auto it = std::find(all.begin(), all.end(), s);
    if (it == all.end()) throw UsageError(std::string(flag) + " " + s + ": no such stage (synth, extend, optimize, relocate, render, eval)");
    return static_cast<size_t>(it - all.begin());
  };
  const size_t first = from.empty() ? 0 : indexOf(from, "--from");
  const size_t last = until.empty() ? all.size() - 1 : indexOf(until, "--until");
  if (first > last) throw UsageError("--from " + from + " comes after --until " + until);
  if (!cfgIn.synth && last == 0) throw UsageError("--until synth: there is no synth stage without input.synth (--synth)");
  if (cfg.synth) {
    cfg.synthParams.tile = cfg.tile;
    cfg.synthParams.validate();
    if (!cfg.frames.empty() || !cfg.iuv.empty())
      throw UsageError("input.synth generates the input: input.frames and input.iuv must be empty");
  } else {
    if (cfg.frames.empty() || cfg.iuv.empty())
      throw UsageError("no input: give input.frames and input.iuv (--frames, --iuv), or input.synth (--synth)");
    for (const auto& [key, path] : {std::pair{"input.frames", cfg.frames}, std::pair{"input.iuv", cfg.iuv}})
      if (!fs::exists(path)) throw UsageError(std::string(key) + ": " + path.string() + ": no such file or folder");
    if (!cfg.masks.empty() && !fs::is_directory(cfg.masks))
      throw UsageError("input.masks: " + cfg.masks.string() + ": no such folder");
  }
  for (const auto& [key, path] : {std::pair{"report.retexture", cfg.retexture}, std::pair{"report.lpips", cfg.lpips}})
    if (!path.empty() && !fs::is_regular_file(path))
      throw UsageError(std::string(key) + ": " + path.string() + ": no such file");
  if (cfg.optimize.method != "adam" && cfg.optimize.method != "gd")
    throw UsageError("optimize.method must be adam or gd, not '" + cfg.optimize.method + "'");
  if (cfg.tile < 8) throw UsageError("tile must be >= 8");
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw UsageError(what);
  };
  const std::string& bg = cfg.background;
  require(bg == "auto" || bg == "alpha" || bg == "white" || bg == "black" || bg == "none",
          "input.background must be auto, alpha, white, black or none, not '" + bg + "'");
  require(cfg.extend.window >= 3 && cfg.extend.stride >= 1 && cfg.extend.maxIterations >= 1 &&
              cfg.extend.freeTexelRadius >= 0,
          "extend.window must be >= 3, extend.stride and extend.max_iterations >= 1, extend.free_texels >= 0");
  require(cfg.optimize.steps >= 1 && cfg.optimize.rate > 0 && cfg.optimize.levels >= 1 && cfg.optimize.levels <= 8 &&
              cfg.optimize.lossEvery >= 0 && cfg.optimize.tolerance >= 0,
          "optimize.steps must be >= 1, optimize.rate > 0, optimize.levels 1..8, optimize.loss_every and "
          "optimize.tolerance >= 0");
  const RelocateParams& rp = cfg.relocate;
  require(rp.colourThreshold > 0 && rp.legThreshold > 0 && rp.referenceCheck >= 0 && rp.smoothing >= 0 &&
              rp.flowSmoothing >= 0 && rp.margin >= 0 && rp.match.patchRadius >= 1 && rp.match.patchRadius <= 20 &&
              rp.match.searchRadius >= 1 && rp.match.iterations >= 0 && rp.match.priorWeight >= 0,
          "relocate: the thresholds must be > 0, relocate.patch 1..20, relocate.search >= 1, the other numbers >= 0");
  require(cfg.fps > 0, "report.fps must be > 0");
  if (cfg.flow != "farneback" && cfg.flow != "dis")
    throw UsageError("relocate.flow must be farneback or dis, not '" + cfg.flow + "'");
  cfg.relocate.flow = parseFlowMethod(cfg.flow);
  selectDevices(listDevices(), effectiveDeviceSpec(cfg.devices));

  MaskOptions masks;
  masks.folder = cfg.masks;
  masks.background = cfg.synth ? "alpha" : cfg.background;
  masks.blackIsBackground = cfg.blackIsBackground;
  const fs::path frames = cfg.synth ? cfg.out / "synth" / "frames" : cfg.frames;
  const fs::path rawIuv = cfg.synth ? cfg.out / "synth" / "iuv" : cfg.iuv;
  auto dirOf = [&](const std::string& s) { return cfg.out / s; };

  // ---- keys: each stage's parameters and the key of the stage before it
  std::vector<std::string> stages;
  for (const auto& s : all)
    if (s != "synth" || cfg.synth) stages.push_back(s);
  std::vector<Field> fields = fieldsOf(cfg);
  std::map<std::string, std::string> keys;
  std::map<std::string, nlohmann::json> params;
  std::string previous = cfg.synth ? "" : fingerprint(cfg.frames) + "|" + fingerprint(cfg.iuv) + "|" + fingerprint(cfg.masks);
  for (const auto& s : stages) {
    nlohmann::json p = nlohmann::json::object();
    for (const Field& f : fields)
      for (const auto& prefix : keysOf(s))
        if (f.key.rfind(prefix, 0) == 0) p[f.key] = valueOf(f.target);
    if (s == "render" || s == "eval") p["retexture_file"] = fingerprint(cfg.retexture);
    if (s == "eval") p["lpips_file"] = fingerprint(cfg.lpips);
    params[s] = p;
    p["stage_version"] = stageVersion(s);
    keys[s] = hex64(fnv1a64(s + "|" + p.dump() + "|" + previous));
    previous = keys[s];
  }

  makeOutputFolder(cfg.out);
  RunResult result;
  const bool sharded = cfg.shard.count > 1;
  const size_t total = std::count_if(stages.begin(), stages.end(), [&](const std::string& s) {
    const size_t k = indexOf(s, "");
    return k >= first && k <= last;
  });
  size_t shown = 0;
  for (const auto& stage : stages) {
    const size_t k = indexOf(stage, "");
    const fs::path dir = dirOf(stage);
    // Shards started together take turns at deciding a stage's folder (one would otherwise
    // clear what another just began), and one of them makes the synthetic input for all.
    std::optional<FileLock> lock;
    lock.emplace(cfg.out / ".run.lock");
    StageState state = readState(dir);
    if (k < first) {
      if (state.key != keys[stage] || !state.complete)
        throw UsageError("--from " + from + ": stage " + stage + " is not done with these parameters (run without --from)");
      continue;
    }
    if (k > last) break;
    ++shown;
    StageOutcome outcome{stage, "done", 0};
    if (state.key == keys[stage] && state.complete) {
      outcome.status = "up to date";
      if (!cfg.quiet) std::fprintf(stderr, "run: [%zu/%zu] %s: up to date (key %s)\n", shown, total, stage.c_str(), keys[stage].c_str());
      result.stages.push_back(outcome);
      if (stage == "eval") {
        result.report = cfg.out / "report";
        result.table = readFile(cfg.out / "eval" / "eval.md");
      }
      continue;
    }
    if (state.key == keys[stage]) {
      outcome.status = "resumed";
    } else if (fs::exists(dir)) {
      // Other parameters or other inputs: what is there belongs to another run of this stage.
      fs::remove_all(dir);
    }
    if (!cfg.quiet)
      std::fprintf(stderr, "run: [%zu/%zu] %s%s (key %s)\n", shown, total, stage.c_str(),
                   outcome.status == "resumed" ? ": resuming" : "", keys[stage].c_str());
    makeOutputFolder(dir);
    writeState(dir, StageState{keys[stage], false, 0}, params[stage]);
    if (stage != "synth") lock.reset();
    const auto start = std::chrono::steady_clock::now();
    bool complete = true;
    if (stage == "synth") {
      SynthJob job;
      job.params = cfg.synthParams;
      job.out = dir;
      job.devices = cfg.devices;
      job.quiet = cfg.quiet;
      runSynth(job);
    } else if (stage == "extend") {
      ExtendJob job;
      job.frames = frames;
      job.iuv = rawIuv;
      job.out = dir;
      job.masks = masks;
      job.params = cfg.extend;
      job.params.tile = cfg.tile;
      job.blackRawIsSpill = cfg.blackRawIsSpill;
      job.devices = cfg.devices;
      job.shard = cfg.shard;
      job.quiet = cfg.quiet;
      runExtendJob(job);
      complete = !sharded;
    } else if (stage == "optimize") {
      OptimizeJob job;
      job.frames = frames;
      job.iuv = dirOf("extend");
      job.out = dir;
      job.masks = masks;
      job.params = cfg.optimize;
      job.tile = cfg.tile;
      job.devices = cfg.devices;
      job.shard = cfg.shard;
      job.quiet = cfg.quiet;
      runOptimizeJob(job);
      complete = !sharded;
    } else if (sharded) {
      // T_o needs every frame: the per-frame stages of this shard are done.
      outcome.status = "waiting for other shards";
      complete = false;
      if (!cfg.quiet)
        std::fprintf(stderr, "run: shard %d/%d done up to optimize; run again without --shard to finish\n",
                     cfg.shard.index, cfg.shard.count);
    } else if (stage == "relocate") {
      RelocateJob job;
      job.frames = frames;
      job.iuv = dirOf("optimize");
      job.out = dir;
      job.masks = masks;
      job.params = cfg.relocate;
      job.tile = cfg.tile;
      job.reference = cfg.reference;
      job.fillFromOthers = cfg.fill;
      job.progressive = !cfg.independent;
      job.chain = cfg.chain;
      job.devices = cfg.devices;
      job.quiet = cfg.quiet;
      runRelocateJob(job);
    } else if (stage == "render") {
      // The product: every frame rebuilt from T_o, and re-textured (face and hands kept).
      fs::path retexture = cfg.retexture;
      if (retexture.empty()) {
        retexture = dir / "grid_atlas.png";
        writeTexture(retexture, gridAtlas(AtlasLayout::densePose(cfg.tile)));
      }
      RenderJob job;
      job.iuv = dirOf("relocate");
      job.frames = frames;
      job.masks = masks;
      job.params.background = "frames";
      job.fps = cfg.fps;
      job.devices = cfg.devices;
      job.quiet = cfg.quiet;
      job.texture = dirOf("relocate") / "texture" / "texture.png";
      job.out = dir / "final.mp4";
      renderSequence(job);
      job.texture = retexture;
      job.params.keepParts = parsePartList("head,hands");
      job.out = dir / "retextured.mp4";
      renderSequence(job);
    } else if (stage == "eval") {
      EvalJob job;
      job.frames = frames;
      job.masks = masks;
      if (cfg.synth)
        job.variants.push_back({"true", cfg.out / "synth" / "gt" / "iuv", cfg.out / "synth" / "gt" / "texture.png", {}});
      job.variants.push_back({"raw", rawIuv, {}, {}});
      job.variants.push_back({"extended", dirOf("extend"), {}, {}});
      job.variants.push_back({"optimized", dirOf("optimize"), {}, {}});
      job.variants.push_back({"relocated", dirOf("relocate"), dirOf("relocate") / "texture" / "texture.png", {}});
      job.lpips = cfg.lpips;
      job.out = dir;
      job.tile = cfg.tile;
      job.devices = cfg.devices;
      job.quiet = cfg.quiet;
      const EvalReport report = runEvalJob(job);
      writeEvalOutputs(dir, report);
      result.table = readFile(dir / "eval.md");  // what a rerun shows too
      writeRunReport(cfg, frames, masks, report, since(start));  // before the stage counts as done
      result.report = cfg.out / "report";
    }
    outcome.seconds = since(start);
    if (complete) writeState(dir, StageState{keys[stage], true, outcome.seconds}, params[stage]);
    result.stages.push_back(outcome);
    if (!complete && outcome.status == "waiting for other shards") break;
  }
  return result;
}

}  // namespace tuv
