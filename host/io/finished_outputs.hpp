#pragma once
// Which frames of an output folder are finished. A job that finishes a frame records its files
// (the frame's last output, its marker, and the files written with it) with their sizes and
// CRC-32s in OUT/.tuv-finished.jsonl, one JSON line per frame appended under a lock, so the
// shards of a run can share the folder. A rerun takes a frame for done only when every file
// recorded with it is still as recorded: one truncated, emptied or changed since (a full disk, a
// copy cut short) is made again, with a warning. A frame without a record (written by an older
// tuv, or killed between its last write and its record) is made again too.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "host/core/files.hpp"

namespace tuv {

// The CRC-32 of a file's bytes; false when it cannot be read.
bool crcOf(const fs::path& file, uint32_t& crc);

class FinishedOutputs {
 public:
  // The record of `folder` as it is now (none yet: nothing is finished).
  explicit FinishedOutputs(const fs::path& folder);

  // Appends the frame whose last output is `marker`, with the `companions` written before it,
  // to the record of `folder`; every file must be in place under `folder`. Safe from threads
  // and processes at once.
  static void record(const fs::path& folder, const fs::path& marker, const std::vector<fs::path>& companions = {});

  // Whether the frame `marker` marks is finished: recorded, with each of `expected` among its files
  // (outputs a flag asks for, such as --png, that an earlier run may not have made), and its files
  // as recorded. A frame recorded but damaged since gets one line on stderr naming the file.
  bool finished(const fs::path& marker, const std::vector<fs::path>& expected = {}) const;
  // The recorded files, of any frame, that are missing or no longer as recorded.
  std::vector<fs::path> damaged() const;

 private:
  struct File {
    std::string name;  // relative to the folder
    uintmax_t size = 0;
    uint32_t crc = 0;
  };
  // Why `file` is not as recorded; "" when it is.
  std::string changeIn(const File& file) const;

  fs::path folder_;
  std::map<std::string, std::vector<File>> frames_;  // marker name -> the files recorded with it, last record wins
};

// The damaged recorded outputs under `folder` and its subfolders (each folder's own record).
std::vector<fs::path> damagedOutputsUnder(const fs::path& folder);

}  // namespace tuv
