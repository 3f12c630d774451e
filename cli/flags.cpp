// The flags and helpers every command shares (cli/commands.hpp).
#include <cstdlib>
#include <set>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"

namespace tuv::cli {

CLI::App* addCommand(CLI::App& root, const std::string& name, const std::string& summary, const std::string& details) {
  CLI::App* app = root.add_subcommand(name, summary);
  if (!details.empty()) app->footer("\n" + details);
  return app;
}

void addDeviceFlags(CLI::App& app, DeviceFlags& flags, bool withShard) {
  app.add_option("--devices", flags.devices,
                 "OpenCL devices: all, cpu, gpu, indices (0,2 or 0-1) or a name substring "
                 "(default: $TUV_DEVICES, else all; see `tuv devices`)");
  if (withShard)
    app.add_option("--shard", flags.shard,
                   "i/N: process only the i-th of N equal blocks of frames (i from 0), e.g. one per cluster job")
        ->capture_default_str();
}

void addMaskFlags(CLI::App& app, MaskFlags& flags) {
  app.add_option("--masks", flags.masks, "folder of masks paired with frames by name (nonzero = person)");
  app.add_option("--background", flags.background,
                 "where the mask comes from without --masks: auto (alpha channel, else a white or black "
                 "backdrop detected at the border), alpha, white, black, none")
      ->capture_default_str();
  app.add_flag("--black-is-background", flags.blackIsBackground,
               "pure black (0,0,0) pixels are background too (alpha-matted frames that zero faint edges; "
               "what the official code does)");
}

MaskOptions maskOptions(const MaskFlags& flags) {
  MaskOptions m;
  m.folder = flags.masks;
  m.background = flags.background;
  m.blackIsBackground = flags.blackIsBackground;
  static const char* modes[] = {"auto", "alpha", "white", "black", "none"};
  for (const char* mode : modes)
    if (m.background == mode) return m;
  throw UsageError("--background must be auto, alpha, white, black or none, not '" + m.background + "'");
}

OutputRecord outputRecord(const CLI::App& app) {
  // Flags that change none of the frames' outputs: where they go, which devices or shard, the
  // summary file, the extra pictures (`tuv extend --png` on a rerun draws the missing ones).
  static const std::set<std::string> ignored = {"--help",  "--help-all", "--out", "--devices",
                                                "--shard", "--json",     "--png", "--plot"};
  // Flags that name files or folders: compared as absolute paths (a path as given depends on
  // the folder the command ran from).
  static const std::set<std::string> paths = {"--frames", "--iuv", "--masks", "--labels"};
  OutputRecord record{app.get_name(), nlohmann::json::object()};
  for (const CLI::Option* option : app.get_options()) {
    const std::string name = option->get_name();
    if (name.empty() || ignored.count(name)) continue;
    std::string value = option->get_default_str();
    if (option->count() > 0) {
      value.clear();
      for (const std::string& r : option->results()) value += (value.empty() ? "" : ",") + r;
    }
    std::error_code ec;
    char* end = nullptr;
    const double number = std::strtod(value.c_str(), &end);
    if (paths.count(name) && !value.empty()) {
      record.flags[name] = fs::weakly_canonical(fs::absolute(value), ec).string();
    } else if (!value.empty() && end && *end == '\0') {
      record.flags[name] = number;  // 0.05 and 0.050 are the same rate
    } else {
      record.flags[name] = value;
    }
  }
  return record;
}

Sampling samplingFrom(const std::string& sampling, bool compat) {
  if (compat) return Sampling::Truncate;
  if (sampling == "bilinear") return Sampling::Bilinear;
  if (sampling == "nearest") return Sampling::Nearest;
  throw UsageError("--sampling must be bilinear or nearest, not '" + sampling + "'");
}

}  // namespace tuv::cli
