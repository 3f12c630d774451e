// The flags and helpers every command shares (cli/commands.hpp).
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"
#include "host/pipeline/eval_job.hpp"

namespace tuv::cli {

CLI::App* addCommand(CLI::App& root, const std::string& name, const std::string& summary, const std::string& details) {
  CLI::App* app = root.add_subcommand(name, summary);
  if (!details.empty()) app->footer("\n" + details);
  return app;
}

void addDeviceFlags(CLI::App& app, std::string& devices) {
  app.add_option("--devices", devices,
                 "OpenCL devices: all, cpu, gpu, indices (0,2 or 0-1) or a name substring "
                 "(default: $TUV_DEVICES, else all; see `tuv devices`)");
}

void addShardFlag(CLI::App& app, std::string& shard) {
  app.add_option("--shard", shard,
                 "i/N: process only the i-th of N equal blocks of frames (i from 0), e.g. one per cluster job")
      ->capture_default_str();
}

Shard shardOf(const CLI::App& app, const std::string& shard) {
  if (app.count("--shard") > 0) return Shard::parse(shard);
  if (const std::optional<Shard> array = Shard::fromSlurmArray()) {
    std::fprintf(stderr, "%s: shard %s from SLURM_ARRAY_TASK_ID\n", app.get_name().c_str(), array->text().c_str());
    return *array;
  }
  return Shard::parse(shard);
}

void addParamFlags(CLI::App& app, const ParamTable& table, const std::vector<std::string>& only) {
  for (const Param& p : table.params()) {
    if (!only.empty() && std::find(only.begin(), only.end(), p.key()) == only.end()) continue;
    const std::string values = p.valuesText();
    const std::string help = p.help() + (values.empty() ? "" : " (" + values + ")");
    if (p.kind() == Param::Kind::Boolean) {
      const bool on = p.defaultsOn();
      // The help says what the parameter does; --no-NAME switches that off.
      app.add_flag_callback(
          p.flag(), [&p, on] { p.assign(!on, p.flag() + ":"); }, on ? "switch off, on by default: " + help : help);
      continue;
    }
    const nlohmann::json value = p.value();
    CLI::Option* option = app.add_option_function<std::string>(
        p.flag(), [&p](const std::string& text) { p.assignText(text, p.flag() + ":"); }, help);
    option->check(CLI::Validator([&p](std::string& text) { return p.checkText(text); }, "", ""));
    option->default_str(value.is_string() ? value.get<std::string>() : value.dump());
    static const char* const types[] = {"INT", "UINT", "NUMBER", "BOOL", "TEXT", "PATH"};
    option->type_name(types[static_cast<int>(p.kind())]);
  }
}

namespace {
// The flags, across commands, that name what a command writes and what it reads.
const std::set<std::string> kWrites = {"--out", "--json", "--video"};
const std::set<std::string> kReads = {"--frames",  "--iuv",          "--masks", "--labels",  "--texture",
                                      "dump",      "--model",        "--run",   "--lpips",   "--retexture",
                                      "--compare", "--ground-truth", "--uv",    "--renders", "--densepose"};

// A flag's value as the record keeps it: paths absolute (a path as given depends on the folder
// the command ran from), numbers as numbers (0.05 and 0.050 are the same rate), else the text.
nlohmann::json recorded(const std::string& value, bool path) {
  std::error_code ec;
  char* end = nullptr;
  const double number = std::strtod(value.c_str(), &end);
  if (path && !value.empty()) return fs::weakly_canonical(fs::absolute(value), ec).string();
  if (!value.empty() && end && *end == '\0') return number;
  return value;
}
}  // namespace

namespace {
// The paths an option names: its values, or its default when `orDefault` and it was not given
// (none for a number: `tuv synth --frames 24` is a count), and for the eval variants their
// folders and atlases.
std::vector<fs::path> pathsOf(const CLI::Option& option, bool orDefault = false) {
  const std::string type = option.get_type_name();
  for (const char* number : {"INT", "UINT", "NUMBER", "FLOAT", "BOOL"})
    if (type.rfind(number, 0) == 0) return {};
  std::vector<std::string> values = option.results();
  if (orDefault && option.count() == 0 && !option.get_default_str().empty()) values = {option.get_default_str()};
  std::vector<fs::path> paths;
  for (const std::string& value : values) {
    if (option.get_name() == "--uv" || option.get_name() == "--renders") {
      const EvalVariant v = option.get_name() == "--uv" ? parseUvVariant(value) : parseRenderVariant(value);
      for (const fs::path& p : {v.iuv, v.texture, v.renders}) paths.push_back(p);
      continue;
    }
    paths.emplace_back(value);
  }
  return paths;
}
}  // namespace

OutputRecord outputRecord(const CLI::App& app) {
  // Flags that change none of the frames' outputs: where they go, which devices or shard, the
  // summary file, the extra pictures (`tuv extend --png` on a rerun draws the missing ones).
  static const std::set<std::string> ignored = {"--help",  "--help-all", "--out", "--devices",
                                                "--shard", "--json",     "--png", "--plot"};
  // Flags that name files or folders (compared as absolute paths).
  static const std::set<std::string> paths = {"--frames", "--iuv", "--masks", "--labels", "--texture", "dump"};
  // Flags whose default changed the outputs, and the value a folder from before them was made at.
  static const std::map<std::string, std::string> behavedBefore = {{"--temporal-mean", "0"}};
  OutputRecord record{app.get_name(), nlohmann::json::object(), {}};
  for (const CLI::Option* option : app.get_options()) {
    const std::string name = option->get_name();
    if (name.empty() || ignored.count(name)) continue;
    std::string value = option->get_default_str();
    if (option->count() > 0) {
      value.clear();
      for (const std::string& r : option->results()) value += (value.empty() ? "" : ",") + r;
    }
    record.flags[name] = recorded(value, paths.count(name) > 0);
    if (kReads.count(name) && !value.empty()) {  // what it names, as it is now (given or by default)
      std::string what;
      for (const fs::path& p : pathsOf(*option, true)) what += contentFingerprint(p) + "|";
      record.inputs[name] = what;
    }
    if (option->count() == 0 || record.flags[name] == recorded(option->get_default_str(), paths.count(name) > 0))
      record.atDefault.insert(name);
    if (behavedBefore.count(name)) record.behavedBefore[name] = recorded(behavedBefore.at(name), false);
  }
  return record;
}

void refuseOutputsOverInputs(const CLI::App& app) {
  std::vector<NamedPath> outputs, inputs;
  for (const CLI::Option* option : app.get_options()) {
    const std::string name = option->get_name();
    if (!kWrites.count(name) && !kReads.count(name)) continue;
    for (const fs::path& p : pathsOf(*option)) (kWrites.count(name) ? outputs : inputs).push_back({name, p});
  }
  refuseOutputsOverInputs(outputs, inputs);
  for (const CLI::App* sub : app.get_subcommands()) refuseOutputsOverInputs(*sub);  // the one given
}

void declareSampling(ParamTable& table, std::string& sampling) {
  table.add("sampling", sampling, "bilinear (normalised bilinear splat) or nearest lookups", {"bilinear", "nearest"});
}

Sampling samplingFrom(const std::string& sampling, bool compat) {
  if (compat) return Sampling::Truncate;
  if (sampling == "bilinear") return Sampling::Bilinear;
  if (sampling == "nearest") return Sampling::Nearest;
  throw UsageError("--sampling must be bilinear or nearest, not '" + sampling + "'");
}

}  // namespace tuv::cli
