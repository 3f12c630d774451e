#include "host/pipeline/run_pipeline.hpp"

#include <cstdio>
#include <optional>
#include <sstream>

#include "host/core/errors.hpp"
#include "host/core/timing.hpp"
#include "host/io/finished_outputs.hpp"
#include "host/pipeline/stage.hpp"

namespace tuv {

namespace {
// The stages this run has (synth only for a generated input), each with its key and the
// parameters that made it (kept in its stage.json for people).
struct PlannedStage {
  std::unique_ptr<Stage> stage;
  size_t index;  // in runStages()
  std::string key;
  nlohmann::json parameters;
};

std::vector<PlannedStage> planStages(const RunConfig& cfg) {
  RunConfig bound = cfg;  // the table binds to the config it declares
  ParamTable table;
  bound.declare(table);
  std::vector<PlannedStage> plan;
  std::string previous =
      cfg.synth ? "" : fingerprint(cfg.frames) + "|" + fingerprint(cfg.iuv) + "|" + fingerprint(cfg.masks.folder);
  // (a dump is the import stage's key file)
  std::vector<std::unique_ptr<Stage>> stages = makeStages();
  for (size_t k = 0; k < stages.size(); ++k) {
    if (!stages[k]->enabled(cfg)) continue;
    nlohmann::json parameters = table.keyValues(stages[k]->keyInputs());
    PlannedStage s{std::move(stages[k]), k, "", std::move(parameters)};
    for (const auto& [name, path] : s.stage->keyFiles(cfg)) s.parameters[name] = fingerprint(path);
    nlohmann::json keyed = s.parameters;
    keyed["stage_version"] = s.stage->version();
    s.key = hex64(fnv1a64(s.stage->name() + "|" + keyed.dump() + "|" + previous));
    previous = s.key;
    plan.push_back(std::move(s));
  }
  return plan;
}

size_t stageIndex(const std::string& name, const char* flag) {
  const auto& all = runStages();
  auto it = std::find(all.begin(), all.end(), name);
  if (it == all.end()) {
    std::string names;
    for (const auto& s : all) names += (names.empty() ? "" : ", ") + s;
    throw UsageError(std::string(flag) + " " + name + ": no such stage (" + names + ")");
  }
  return static_cast<size_t>(it - all.begin());
}

// The stages --from and --until pick, as indices into runStages().
std::pair<size_t, size_t> stageRange(const RunConfig& cfg, const std::string& from, const std::string& until) {
  const size_t first = from.empty() ? 0 : stageIndex(from, "--from");
  const size_t last = until.empty() ? runStages().size() - 1 : stageIndex(until, "--until");
  if (first > last) throw UsageError("--from " + from + " comes after --until " + until);
  // --until an input stage this run does not have (synth without input.synth, import without
  // input.densepose) would run nothing.
  const std::vector<std::unique_ptr<Stage>> stages = makeStages();
  bool any = false;
  for (size_t k = 0; k <= last; ++k) any = any || stages[k]->enabled(cfg);
  if (!any)
    throw UsageError("--until " + until + ": this run has no " + until + " stage (" +
                     (until == "synth" ? "input.synth, --synth" : "input.densepose, --densepose") + " makes one)");
  return {first, last};
}

// Whether a complete stage's outputs are as they were written; one damaged since (a full disk, a
// copy cut short) makes the stage resume, which makes it again.
bool outputsWhole(const StageContext& ctx, const std::string& name) {
  const std::vector<fs::path> damaged = damagedOutputsUnder(ctx.dir(name));
  if (!damaged.empty() && !ctx.config.quiet)
    std::fprintf(stderr, "run: %s: %zu output(s) damaged since they were written (%s): making them again\n",
                 name.c_str(), damaged.size(), damaged.front().string().c_str());
  return damaged.empty();
}

// RUN/.<stage>.replaced: the stage's last finished outputs while a run of it with other parameters
// has not finished. A run refused on its values (which a stage may find only once it starts: a
// reference frame the input lacks, a network too large) puts them back as they were; a run with
// their parameters takes them back; the stage finishing deletes them.
fs::path replacedDir(const StageContext& ctx, const std::string& name) {
  return ctx.config.out / ("." + name + ".replaced");
}

void removeFolder(const fs::path& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  if (ec) throw InputError(dir.string(), "cannot remove: " + ec.message());
}

void moveFolder(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) throw InputError(from.string(), "cannot move to " + to.string() + ": " + ec.message());
}

// Its writers hold this shared while they run the stage (shards of one run share it).
fs::path writersLock(const StageContext& ctx, const std::string& name) {
  return ctx.config.out / ("." + name + ".writers.lock");
}

// The set-aside outputs made with `key`, when there are: back in the stage's folder, unless
// another run is writing that folder now. Under the run's lock.
bool takeBackReplaced(const StageContext& ctx, const std::string& name, const std::string& key) {
  const fs::path replaced = replacedDir(ctx, name);
  const StageState was = readStageState(replaced);
  if (was.key != key || !was.complete) return false;
  const FileLock alone = FileLock::ifFree(writersLock(ctx, name), FileLock::Mode::Exclusive);
  if (!alone.held()) return false;  // runStage refuses to replace it
  removeFolder(ctx.dir(name));
  moveFolder(replaced, ctx.dir(name));
  if (!ctx.config.quiet)
    std::fprintf(stderr, "run: %s: the outputs made with these parameters taken back\n", name.c_str());
  return true;
}

// The stage's writers' lock, held shared while this run writes its folder. `replacing` (other
// parameters or other inputs): what is there belongs to another run of this stage. Replacing what
// another run is writing is refused (two runs with other parameters would mix their frames);
// finished, it is set aside (replacing older ones: `setAside`); unfinished, it goes.
FileLock claimStageFolder(const StageContext& ctx, const std::string& name, const StageState& state, bool replacing,
                          bool& setAside) {
  const fs::path dir = ctx.dir(name), replaced = replacedDir(ctx, name);
  setAside = false;
  if (!replacing)  // an exclusive one is only taken under the run's lock
    return FileLock(writersLock(ctx, name), FileLock::Mode::Shared);
  FileLock writing = FileLock::ifFreeOr(writersLock(ctx, name), FileLock::Mode::Exclusive,
                                        dir.string() + ": another `tuv run` is writing it now with other parameters " +
                                            "(key " + state.key + "): wait for it to end, or give another --out");
  writing.share();
  if (state.complete) {
    removeFolder(replaced);
    moveFolder(dir, replaced);
    setAside = true;
  } else {
    removeFolder(dir);
  }
  return writing;
}

// Runs one stage that is not up to date; false when it waits for other shards. `state`: what its
// folder holds now.
bool runStage(PlannedStage& p, const StageContext& ctx, const StageState& state, std::optional<FileLock>& lock,
              RunResult& result) {
  const RunConfig& cfg = ctx.config;
  const std::string name = p.stage->name();
  const fs::path dir = ctx.dir(name), replaced = replacedDir(ctx, name);
  const bool resumed = state.key == p.key;
  const bool shardsFrames = ctx.sharded() && p.stage->sharding() == Stage::Sharding::PerFrame;  // this shard's alone
  bool setAside = false;
  const FileLock writing = claimStageFolder(ctx, name, state, !resumed && fs::exists(dir), setAside);
  makeOutputFolder(dir);
  writeStageState(dir, StageState{p.key, false, 0}, p.parameters);
  // A stage run whole keeps the lock: the first shard does it for all, the others find it done.
  if (p.stage->sharding() != Stage::Sharding::Whole) lock.reset();
  StageOutcome outcome{name, resumed ? "resumed" : "done", 0};
  const auto start = Clock::now();
  if (ctx.sharded() && p.stage->sharding() == Stage::Sharding::Unsharded) {
    outcome.status = "waiting for other shards";  // e.g. T_o needs every frame
    result.stages.push_back(outcome);
    if (!cfg.quiet)
      std::fprintf(stderr, "run: shard %d/%d done; %s needs every frame: run again without --shard to finish\n",
                   cfg.shard.index, cfg.shard.count, name.c_str());
    return false;
  }
  // A shard's refusal puts nothing back in a stage other shards may be writing into: the set-aside
  // outputs stay where a run with their values takes them back. A failure to put them back leaves
  // them there too, and the refusal is what the user sees.
  auto putBack = [&] {
    if (!setAside || shardsFrames) return;
    try {
      if (!lock) lock.emplace(cfg.out / ".run.lock");
      removeFolder(dir);
      moveFolder(replaced, dir);
    } catch (const std::exception&) {
    }
  };
  try {
    p.stage->run(ctx, result);
  } catch (const UsageError&) {
    putBack();
    throw;
  } catch (const InputError&) {
    putBack();
    throw;
  }
  outcome.seconds = secondsSince(start);
  // A shard has done only its frames: the stage completes in the run without --shard.
  if (!shardsFrames) {
    writeStageState(dir, StageState{p.key, true, outcome.seconds}, p.parameters);
    removeFolder(replaced);
  }
  result.stages.push_back(outcome);
  return true;
}

// Where the run's input lives (generated, imported, or the user's) and the masks the stages use.
StageContext contextOf(const RunConfig& cfg) {
  StageContext ctx{cfg,
                   cfg.synth ? cfg.out / "synth" / "frames" : cfg.frames,
                   cfg.synth                ? cfg.out / "synth" / "iuv"
                   : !cfg.densepose.empty() ? cfg.out / "import"
                                            : cfg.iuv,
                   cfg.masks,
                   {}};
  if (cfg.synth) ctx.inputMasks.background = "alpha";
  ctx.masks.folder = absoluteNormal(ctx.dir("masks"));
  return ctx;
}

// What the stage's folder holds for this run, its own set-aside outputs taken back first. Under the run's lock.
StageState currentState(const StageContext& ctx, const PlannedStage& p) {
  const std::string name = p.stage->name();
  const StageState state = readStageState(ctx.dir(name));
  return state.key != p.key && takeBackReplaced(ctx, name, p.key) ? readStageState(ctx.dir(name)) : state;
}
}  // namespace

const std::vector<std::string>& runStages() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& s : makeStages()) n.push_back(s->name());
    return n;
  }();
  return names;
}

RunResult runPipeline(const RunConfig& cfg, const std::string& from, const std::string& until) {
  // ---- everything checked before anything starts
  if (cfg.out.empty()) throw UsageError("no run folder: give --out");
  const auto [first, last] = stageRange(cfg, from, until);
  cfg.validate();
  selectDevices(listDevices(), effectiveDeviceSpec(cfg.devices));
  std::vector<PlannedStage> plan = planStages(cfg);

  const StageContext ctx = contextOf(cfg);
  makeOutputFolder(cfg.out);
  {  // for `tuv train --run`; under the run's lock, as shards started together share the folder
    FileLock lock(cfg.out / ".run.lock");
    writeRunInput(cfg.out, {ctx.frames, ctx.rawIuv, ctx.masks});
  }
  RunResult result;
  const size_t total = std::count_if(plan.begin(), plan.end(), [first = first, last = last](const auto& p) {
    return p.index >= first && p.index <= last;
  });
  size_t shown = 0;
  for (PlannedStage& p : plan) {
    const std::string name = p.stage->name();
    // Shards started together take turns at deciding a stage's folder (one would otherwise
    // clear what another just began).
    std::optional<FileLock> lock;
    lock.emplace(cfg.out / ".run.lock");
    const StageState state = currentState(ctx, p);
    if (p.index < first) {
      if (state.key != p.key || !state.complete)
        throw UsageError("--from " + from + ": stage " + name +
                         " is not done with these parameters (run without --from)");
      continue;
    }
    if (p.index > last) break;
    const bool resumed = state.key == p.key, upToDate = resumed && state.complete && outputsWhole(ctx, name);
    if (!cfg.quiet)
      std::fprintf(stderr, "run: [%zu/%zu] %s%s (key %s)\n", ++shown, total, name.c_str(),
                   upToDate  ? ": up to date"
                   : resumed ? ": resuming"
                             : "",
                   p.key.c_str());
    if (upToDate) {
      result.stages.push_back({name, "up to date", 0});
      removeFolder(replacedDir(ctx, name));  // left by a run stopped as it finished
      p.stage->upToDate(ctx, result);
    } else if (!runStage(p, ctx, state, lock, result)) {
      break;
    }
  }
  return result;
}

}  // namespace tuv
