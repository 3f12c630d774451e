#pragma once
// Small file-system helpers shared by every stage: natural order of frame names,
// atomic output (temporary name, then rename) and stable content hashing.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace tuv {

namespace fs = std::filesystem;

// "frame2" < "frame10": digit runs compare by value, everything else by character.
bool naturalLess(const std::string& a, const std::string& b);
void naturalSort(std::vector<fs::path>& paths);

// ".PNG" -> ".png": extensions compare case-insensitively everywhere.
std::string lowerExtension(const fs::path& path);

// `path` made absolute, without "." and ".." (what records and job scripts hold).
fs::path absoluteNormal(const fs::path& path);

// The frame name an output or an IUV file pairs by: the file stem with a trailing
// "_IUV"/"_iuv" removed (frame12_IUV.png -> frame12).
std::string frameKey(const fs::path& path);

// Writes through a hidden temporary file in the same folder and renames it into place,
// so a reader (or a rerun after a kill) never sees a half-written file.
void writeFileAtomic(const fs::path& path, const std::string& bytes);
void writeImageAtomic(const fs::path& path, const cv::Mat& image);
// For writers that take a file name (videos, .flo): write to temporaryFor(path), then
// renameIntoPlace(tmp, path), which removes the temporary and throws if the rename fails.
fs::path temporaryFor(const fs::path& path);
void renameIntoPlace(const fs::path& tmp, const fs::path& path);
// Removes temporaries an interrupted run left behind in a folder (not those a running process
// on this machine, or any process on another machine, may still be writing).
void removeStaleTemporaries(const fs::path& folder);
// Creates an output folder (and its parents) and clears stale temporaries; InputError if it cannot.
void makeOutputFolder(const fs::path& folder);

// A path a command reads or writes, with the flag or config key that named it.
struct NamedPath {
  std::string name;  // "--iuv", "input.frames"
  fs::path path;
};
// UsageError when an output is one of the inputs, lies inside one or holds one (links followed,
// so two spellings of one folder are one): the outputs would overwrite what they are made from.
// Empty paths are skipped. Call before anything is written.
void refuseOutputsOverInputs(const std::vector<NamedPath>& outputs, const std::vector<NamedPath>& inputs);

// 64-bit FNV-1a: stable across builds and machines (std::hash is not).
uint64_t fnv1a64(const void* data, size_t size, uint64_t seed = 1469598103934665603ull);
uint64_t fnv1a64(const std::string& s, uint64_t seed = 1469598103934665603ull);
std::string hex64(uint64_t v);

std::string readFile(const fs::path& path);  // throws InputError

// A folder's own regular files, sorted, but those whose names start with `leftOut` (when given);
// a file alone; nothing for an empty path.
std::vector<fs::path> ownFiles(const fs::path& p, const std::string& leftOut = "");

// What a file or a folder (its own files) is, for `tuv run`'s keys: each file's name, size and
// modification time (a folder's writers' lock, .tuv-writers.lock, left out). "" for an empty path.
std::string fingerprint(const fs::path& p);

// A private folder under the system's temporary one ("<prefix>-" and six random characters, mode
// 0700, made by mkdtemp), removed with everything in it when the object goes: where an embedded
// script and its output live. Error when it cannot be made.
struct ScratchFolder {
  explicit ScratchFolder(const std::string& prefix);
  ~ScratchFolder();
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
  fs::path path;
};

// An advisory lock (flock) on `file`, created if need be, held while the object lives:
// processes sharing a folder (the shards of one `tuv run`) take turns with an exclusive one, and
// the writers of one folder hold a shared one while they write (claimOutputFolder).
class FileLock {
 public:
  enum class Mode { Exclusive, Shared };
  FileLock() = default;                                                  // holds nothing
  explicit FileLock(const fs::path& file, Mode mode = Mode::Exclusive);  // waits; InputError if it cannot
  // The lock if no other process holds it against `mode` now, else one that holds nothing.
  static FileLock ifFree(const fs::path& file, Mode mode);
  // The same, or UsageError(`refusal`) when another holds it.
  static FileLock ifFreeOr(const fs::path& file, Mode mode, const std::string& refusal);
  bool held() const { return fd_ >= 0; }
  void share();  // an exclusive lock made shared
  FileLock(FileLock&& other) noexcept;
  FileLock& operator=(FileLock&& other) noexcept;
  ~FileLock();

 private:
  FileLock(const fs::path& file, Mode mode, bool wait);
  int fd_ = -1;
};

}  // namespace tuv
