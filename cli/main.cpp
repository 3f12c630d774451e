// tuv: the TemporalUV command line. Usage errors exit 2, run-time errors exit 1, each with one
// line "tuv: error: <what>: <why>" on stderr.
#include <cstdio>
#include <cstdlib>
#include <set>
#include <vector>

#include "cli/commands.hpp"
#include "host/common/errors.hpp"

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

int main(int argc, char** argv) {
  using namespace tuv;
  CLI::App app{
      "TemporalUV: complete, temporally coherent UV maps for videos of clothed people.\n"
      "Frames + raw DensePose/SMPL UVs in; UV maps, one texture and re-textured video out."};
  app.require_subcommand(1);
  app.footer(
      "\nA sequence goes: tuv extend (raw IUV -> P^e), tuv optimize (-> P^o), tuv relocate (-> P^f, T_o),\n"
      "then tuv render (re-texturing); tuv eval measures any of them.\n"
      "tuv run does it all in one resumable run folder (tuv run --synth --out run for a generated\n"
      "sequence); `tuv <command> --help` describes each.");
  app.set_help_all_flag("--help-all", "help for every command");
  const std::vector<cli::Command> commands = {cli::addDevicesCommand(app), cli::addTextureCommand(app),
                                              cli::addRenderCommand(app), cli::addSynthCommand(app), cli::addExtendCommand(app),
                                              cli::addOptimizeCommand(app), cli::addRelocateCommand(app), cli::addEvalCommand(app), cli::addRunCommand(app),
                                              cli::addDemoCommand(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string msg = e.what();
    for (auto& c : msg)
      if (c == '\n') c = ' ';
    std::fprintf(stderr, "tuv: error: %s (see tuv --help)\n", msg.c_str());
    return 2;
  }
  try {
    for (const auto& c : commands)
      if (c.app->parsed()) return c.run();
    return 2;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "tuv: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::string msg = describe(e);
    // One line: a build log (or any multi-line detail) follows on the next lines only then.
    std::fprintf(stderr, "tuv: error: %s\n", msg.c_str());
    return 1;
  }
}
