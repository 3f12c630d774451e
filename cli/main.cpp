// tuv: the TemporalUV command line. Usage errors exit 2, run-time errors exit 1, each with one
// line "tuv: error: <what>: <why>" on stderr.
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"
#include "host/runtime/opencl.hpp"

int main(int argc, char** argv) {
  using namespace tuv;
  CLI::App app{
      "TemporalUV: complete, temporally coherent UV maps for videos of clothed people.\n"
      "Frames + raw DensePose/SMPL UVs in; UV maps, one texture and re-textured video out."};
  app.require_subcommand(1);
  app.footer(
      "\nA sequence goes: tuv extend (raw IUV -> P^e), tuv optimize (-> P^o), tuv relocate (-> P^f, T_o),\n"
      "then tuv render (re-texturing); tuv eval measures any of them. tuv train learns the generator\n"
      "from a finished run; tuv infer gives P^g for frames never preprocessed, tuv tryon renders any\n"
      "atlas through it in new poses.\n"
      "tuv run does it all in one resumable run folder (tuv run --synth --out run for a generated\n"
      "sequence); `tuv <command> --help` describes each.");
  app.set_help_all_flag("--help-all", "help for every command");
  const std::vector<cli::Command> commands = {
      cli::addDevicesCommand(app),  cli::addTextureCommand(app), cli::addRenderCommand(app),
      cli::addSynthCommand(app),    cli::addExtendCommand(app),  cli::addOptimizeCommand(app),
      cli::addRelocateCommand(app), cli::addEvalCommand(app),    cli::addRunCommand(app),
      cli::addTrainCommand(app),    cli::addInferCommand(app),   cli::addTryonCommand(app),
      cli::addImportCommand(app),   cli::addMasksCommand(app),   cli::addSmoothCommand(app),
      cli::addClusterCommand(app),  cli::addBenchCommand(app),   cli::addDemoCommand(app)};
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
    cli::refuseOutputsOverInputs(app);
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
