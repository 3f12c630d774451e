#pragma once
// Each subcommand registers its flags on the root app and returns the action to run once the
// command line has parsed. Flag names follow DESIGN §6, shared by every command.
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "host/io/frames.hpp"
#include "host/orchestrator/scheduler.hpp"
#include "host/io/output_record.hpp"
#include "host/warp/warp.hpp"

namespace tuv::cli {

struct Command {
  CLI::App* app;             // the subcommand, to know whether it was the one given
  std::function<int()> run;  // returns the exit code
};

Command addDevicesCommand(CLI::App& root);
Command addTextureCommand(CLI::App& root);
Command addRenderCommand(CLI::App& root);
Command addDemoCommand(CLI::App& root);
Command addSynthCommand(CLI::App& root);
Command addExtendCommand(CLI::App& root);
Command addOptimizeCommand(CLI::App& root);
Command addRelocateCommand(CLI::App& root);
Command addEvalCommand(CLI::App& root);
Command addRunCommand(CLI::App& root);

// A subcommand with a one-line summary (what `tuv --help` lists) and a longer description
// printed under its own flags by `tuv <command> --help`.
CLI::App* addCommand(CLI::App& root, const std::string& name, const std::string& summary, const std::string& details = "");

// Shared flags.
struct DeviceFlags {
  std::string devices;
  std::string shard = "0/1";
};
void addDeviceFlags(CLI::App& app, DeviceFlags& flags, bool withShard = true);

struct MaskFlags {
  std::string masks;
  std::string background = "auto";
  bool blackIsBackground = false;
};
void addMaskFlags(CLI::App& app, MaskFlags& flags);
MaskOptions maskOptions(const MaskFlags& flags);

// The command's flags as parsed, for claimOutputFolder (host/io/output_record.hpp).
OutputRecord outputRecord(const CLI::App& app);

// --sampling bilinear|nearest, overridden by --compat (the official code's conventions).
Sampling samplingFrom(const std::string& sampling, bool compat);

}  // namespace tuv::cli
