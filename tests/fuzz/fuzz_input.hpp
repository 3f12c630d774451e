#pragma once
// What the harnesses share. The readers take paths, so each input is written to one file of
// this process first; the errors a reader is meant to throw for a bad file (tuv::Error and its
// InputError, UsageError) end the input normally. Anything else escapes to libFuzzer, which
// reports it as a crash, like a sanitizer report, an abort, a hang or a huge allocation.
#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <string>

#include "host/core/errors.hpp"
#include "host/core/files.hpp"

namespace tuv::fuzz {

// A folder of this process under $TMPDIR (run_fuzz.sh points it into the build folder), removed
// at exit.
class InputFolder {
 public:
  InputFolder() : path_(fs::temp_directory_path() / ("tuv-fuzz-" + std::to_string(getpid()))) {
    fs::create_directories(path_);
  }
  ~InputFolder() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// The input as the file `name` (the extension some readers go by).
inline fs::path writeInput(const uint8_t* data, size_t size, const std::string& name) {
  static const InputFolder folder;
  const fs::path file = folder.path() / name;
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return file;
}

template <class Read>
int readRefusingBadFiles(Read&& read) {
  try {
    read();
  } catch (const tuv::Error&) {
    // the reader refused the file with its own error: the outcome the harness wants for junk
  }
  return 0;
}

}  // namespace tuv::fuzz
