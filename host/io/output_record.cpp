#include "host/io/output_record.hpp"

#include <cstdio>
#include <set>

#include "host/core/errors.hpp"
#include "host/io/finished_outputs.hpp"

namespace tuv {

namespace {
const char* const kWriters = ".tuv-writers.lock";  // held shared by each writer of the folder

std::string shown(const nlohmann::json& value) {
  if (value.is_null() || value == "") return "(not given)";
  if (value.is_number()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", value.get<double>());
    return buf;
  }
  return value.is_string() ? value.get<std::string>() : value.dump();
}

// "--steps 300 (now 100)" for the first flag, in name order, whose value differs.
std::string firstDifference(const nlohmann::json& before, const nlohmann::json& now) {
  std::set<std::string> names;
  for (auto it = before.begin(); it != before.end(); ++it) names.insert(it.key());
  for (auto it = now.begin(); it != now.end(); ++it) names.insert(it.key());
  for (const std::string& name : names) {
    const nlohmann::json a = before.contains(name) ? before[name] : nlohmann::json();
    const nlohmann::json b = now.contains(name) ? now[name] : nlohmann::json();
    if (a != b) return name + " " + shown(a) + " (now " + shown(b) + ")";
  }
  return "other flags";
}

// The first input flag, in name order, whose fingerprint differs.
std::string changedInput(const nlohmann::json& before, const nlohmann::json& now) {
  for (auto it = now.begin(); it != now.end(); ++it)
    if (!before.contains(it.key()) || before[it.key()] != it.value()) return it.key();
  return "an input";
}

// Whether any output is in the folder (a run that failed on its input leaves only empty
// subfolders).
bool holdsOutputs(const fs::path& out) {
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(out, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file(ec) && it->path().filename().string().rfind(".tuv-", 0) != 0)
      return true;  // not the record, its lock, or a crashed writer's temporary
  return false;
}
}  // namespace

std::string contentFingerprint(const fs::path& p) {
  if (p.empty()) return "";
  std::error_code ec;
  std::string listing;
  for (const fs::path& f : ownFiles(p, ".tuv-")) {
    uint32_t crc = 0;
    crcOf(f, crc);  // an unreadable file hashes as 0, and the job that reads it says why
    listing += f.filename().string() + ':' + std::to_string(fs::file_size(f, ec)) + ':' + std::to_string(crc) + ';';
  }
  return hex64(fnv1a64(listing));
}

FileLock soleWriter(const fs::path& folder, const std::string& command) {
  return FileLock::ifFreeOr(folder / kWriters, FileLock::Mode::Exclusive,
                            folder.string() + ": another `tuv " + command +
                                "` is writing into it now: wait for it to end, or give another --out");
}

namespace {
// A writer's share of OUT's lock; refused when a sole writer (tuv train) holds it.
FileLock sharedWriter(const fs::path& out, const std::string& command) {
  return FileLock::ifFreeOr(
      out / kWriters, FileLock::Mode::Shared,
      out.string() + ": another tuv holds it alone (a `tuv train`?): give `tuv " + command + "` another --out");
}

// Flags added to tuv after the folder `before` records was made, still at their defaults, change
// nothing; those whose default changed the outputs read as what the older tuv did.
void completeOlderRecord(nlohmann::json& before, const OutputRecord& record) {
  if (!before.contains("flags") || !before["flags"].is_object()) return;
  nlohmann::json& flags = before["flags"];
  for (const auto& [name, value] : record.flags.items()) {
    if (flags.contains(name)) continue;
    if (record.behavedBefore.contains(name))
      flags[name] = record.behavedBefore.at(name);
    else if (record.atDefault.count(name))
      flags[name] = value;
  }
}
}  // namespace

FileLock claimOutputFolder(const fs::path& out, const OutputRecord& record) {
  if (record.flags.is_null()) return {};
  const FileLock turn(out / ".tuv-flags.lock");  // shards started together check one at a time
  const fs::path file = out / ".tuv-flags.json";
  nlohmann::json now = {{"command", record.command}, {"flags", record.flags}};
  if (!record.inputs.empty()) now["inputs"] = record.inputs;
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    writeFileAtomic(file, now.dump(2) + "\n");
    return sharedWriter(out, record.command);
  }
  nlohmann::json before;
  try {
    before = nlohmann::json::parse(readFile(file));
  } catch (const nlohmann::json::exception&) {
    throw InputError(file.string(), "not a record of the flags that made this folder; remove it to go on");
  }
  completeOlderRecord(before, record);
  // A record from before input fingerprints matches the inputs as they are; it is not rewritten
  // (a run keyed on this folder would see it change).
  if (before.is_object() && !before.contains("inputs") && now.contains("inputs")) before["inputs"] = now["inputs"];
  if (before == now) return sharedWriter(out, record.command);
  const std::string command = before.value("command", std::string("?"));
  if (!holdsOutputs(out)) {  // nothing made the old way yet: the new flags, unless its writer is still at it
    FileLock alone = soleWriter(out, command);
    writeFileAtomic(file, now.dump(2) + "\n");
    alone.share();
    return alone;
  }
  const nlohmann::json beforeFlags = before.value("flags", nlohmann::json::object());
  const std::string why = command != record.command ? "made by `tuv " + command + "`, not `tuv " + record.command + "`"
                          : beforeFlags != record.flags
                              ? "made with " + firstDifference(beforeFlags, record.flags)
                              : "made from " +
                                    changedInput(before.value("inputs", nlohmann::json::object()), record.inputs) +
                                    " as it was then, which has changed since (a file's size, time or content)";
  throw UsageError(out.string() + ": " + why +
                   "; its frames would be kept beside new ones: give another --out, or remove the folder to start "
                   "again");
}

}  // namespace tuv
