#pragma once
// What made a standalone command's output folder: the command and its flags, kept in
// OUT/.tuv-flags.json from the first run on. The per-frame stages resume by keeping the frames
// already in OUT, so a rerun with other flags would put new frames beside ones made the old
// way; instead it is refused, naming the first flag that differs. A folder that holds nothing
// yet (a run that failed on its input) takes the new flags. (`tuv run` keys its stages
// itself and keeps no record.)
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "host/core/files.hpp"

namespace tuv {

struct OutputRecord {
  std::string command;   // "optimize"
  nlohmann::json flags;  // flag -> value as given (paths made absolute); null: keep no record
  // The flags left at their defaults. A record made by an older tuv lacks the flags added since;
  // those still match while they are at their defaults (the older tuv's behaviour).
  std::set<std::string> atDefault;
  // Flags whose default changed what the command writes (tuv infer --temporal-mean): the value an
  // older tuv, which lacked them, wrote as. A record without one matches that value, given or not.
  nlohmann::json behavedBefore = nlohmann::json::object();
  // What each input flag named was when the record was made (contentFingerprint), so that a
  // rerun over a model, texture or IUV folder replaced since is not taken for done, while one over
  // inputs made again the same (a rerun of the command before) is. A record made by an older tuv
  // lacks them: they match what is there now.
  nlohmann::json inputs = nlohmann::json::object();
};

// What a file or a folder (its own files, not its .tuv-* bookkeeping) holds: each file's name,
// size and the CRC-32 of all its bytes, hashed; times left out. "" for an empty path.
std::string contentFingerprint(const fs::path& p);

// Call once OUT exists and before anything is written into it. Throws UsageError when OUT holds
// files made with another command or other flags, or when another tuv writes into it now with
// other flags; otherwise (re)writes the record. Keep what it returns while writing: a shared
// lock that tells the other writers of OUT (the shards of one job share it) that it is in use.
[[nodiscard]] FileLock claimOutputFolder(const fs::path& out, const OutputRecord& record);

// For a folder one process writes at a time (a model folder): UsageError naming `command` when
// another holds it; keep what it returns while writing.
[[nodiscard]] FileLock soleWriter(const fs::path& folder, const std::string& command);

}  // namespace tuv
