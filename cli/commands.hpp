#pragma once
// Each subcommand registers its flags on the root app and returns the action to run once the
// command line has parsed. Flag names are shared by every command (docs/ARCHITECTURE.md, "Command line").
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "host/core/params.hpp"
#include "host/io/frames.hpp"
#include "host/io/output_record.hpp"
#include "host/orchestrator/scheduler.hpp"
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
Command addTrainCommand(CLI::App& root);
Command addInferCommand(CLI::App& root);
Command addTryonCommand(CLI::App& root);
Command addImportCommand(CLI::App& root);  // its densepose subcommand
Command addMasksCommand(CLI::App& root);
Command addSmoothCommand(CLI::App& root);
Command addClusterCommand(CLI::App& root);  // submit, status
Command addBenchCommand(CLI::App& root);

// A subcommand with a one-line summary (what `tuv --help` lists) and a longer description
// printed under its own flags by `tuv <command> --help`.
CLI::App* addCommand(CLI::App& root, const std::string& name, const std::string& summary,
                     const std::string& details = "");

// Shared flags.
// --devices SPEC; --shard i/N, kept as text until the command runs (Shard::parse).
void addDeviceFlags(CLI::App& app, std::string& devices);
void addShardFlag(CLI::App& app, std::string& shard);
// The shard to run: --shard when given; else a SLURM array task's own (Shard::fromSlurmArray,
// said on stderr); else all frames.
Shard shardOf(const CLI::App& app, const std::string& shard);

// One flag per parameter of the table (host/core/params.hpp): --NAME VALUE, a switch for a
// boolean (--no-NAME for one that is on by default). Every value is parsed and range-checked by
// the table, as `tuv run`'s config and --set are; a refused value is a usage error naming the flag.
// The table must outlive the app.
// `only`: just these keys (empty: all).
void addParamFlags(CLI::App& app, const ParamTable& table, const std::vector<std::string>& only = {});

// The command's flags as parsed, for claimOutputFolder (host/io/output_record.hpp).
OutputRecord outputRecord(const CLI::App& app);

// Refuses (UsageError) a command line whose output (--out, --json, --video) is, lies inside or holds
// one of its inputs (--frames, --iuv, --model, ...): checked for the command given, before it runs.
void refuseOutputsOverInputs(const CLI::App& app);

// --sampling bilinear|nearest, overridden by --compat (the official code's conventions).
void declareSampling(ParamTable& table, std::string& sampling);
Sampling samplingFrom(const std::string& sampling, bool compat);

}  // namespace tuv::cli
