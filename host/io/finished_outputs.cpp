#include "host/io/finished_outputs.hpp"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"

namespace tuv {

bool crcOf(const fs::path& file, uint32_t& crc) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  uLong c = crc32(0L, Z_NULL, 0);
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const std::streamsize n = in.gcount();
    if (n > 0) c = crc32(c, reinterpret_cast<const Bytef*>(buffer.data()), static_cast<uInt>(n));
  }
  if (in.bad()) return false;
  crc = static_cast<uint32_t>(c);
  return true;
}

namespace {
constexpr const char* kRecordName = ".tuv-finished.jsonl";
constexpr const char* kLockName = ".tuv-finished.lock";

std::string relativeName(const fs::path& folder, const fs::path& file) {
  const fs::path rel = file.lexically_relative(folder);
  if (rel.empty() || *rel.begin() == "..")
    throw Error("internal: " + file.string() + " recorded as an output of " + folder.string());
  return rel.generic_string();
}

// Appends one line with a single write(): O_APPEND keeps lines whole between the writers the
// lock lets through one at a time.
void appendLine(const fs::path& file, const std::string& line) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(file.string(), std::string("cannot write: ") + std::strerror(errno));
  const ssize_t n = ::write(fd, line.data(), line.size());
  const int e = errno;
  ::close(fd);
  if (n != static_cast<ssize_t>(line.size()))
    throw InputError(file.string(), std::string("cannot write: ") + (n < 0 ? std::strerror(e) : "short write"));
}
}  // namespace

FinishedOutputs::FinishedOutputs(const fs::path& folder) : folder_(folder) {
  std::ifstream in(folder / kRecordName);
  std::string line;
  while (std::getline(in, line)) {
    try {  // a line cut short by a kill is no record
      const nlohmann::json j = nlohmann::json::parse(line);
      std::vector<File> files;
      for (const auto& f : j.at("files")) files.push_back({f.at(0), f.at(1), f.at(2)});
      frames_[j.at("frame").get<std::string>()] = files;
    } catch (const nlohmann::json::exception&) {
    }
  }
}

void FinishedOutputs::record(const fs::path& folder, const fs::path& marker, const std::vector<fs::path>& companions) {
  nlohmann::json files = nlohmann::json::array();
  std::vector<fs::path> all = companions;
  all.push_back(marker);
  for (const fs::path& file : all) {
    uint32_t crc = 0;
    std::error_code ec;
    const uintmax_t size = fs::file_size(file, ec);
    if (ec || !crcOf(file, crc)) throw InputError(file.string(), "cannot read back what was just written");
    files.push_back({relativeName(folder, file), size, crc});
  }
  const nlohmann::json line{{"frame", relativeName(folder, marker)}, {"files", files}};
  const FileLock lock(folder / kLockName);
  appendLine(folder / kRecordName, line.dump() + "\n");
}

std::string FinishedOutputs::changeIn(const File& file) const {
  const fs::path path = folder_ / file.name;
  std::error_code ec;
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) return "missing";
  if (size != file.size) return std::to_string(size) + " bytes, " + std::to_string(file.size) + " when it was written";
  uint32_t crc = 0;
  if (!crcOf(path, crc)) return "unreadable";
  return crc == file.crc ? "" : "its bytes changed since it was written (CRC-32)";
}

bool FinishedOutputs::finished(const fs::path& marker, const std::vector<fs::path>& expected) const {
  const auto it = frames_.find(relativeName(folder_, marker));
  std::error_code ec;
  if (it == frames_.end() || !fs::exists(marker, ec)) return false;  // removed: to be made again, nothing to say
  for (const fs::path& file : expected) {
    const std::string name = relativeName(folder_, file);
    if (std::none_of(it->second.begin(), it->second.end(), [&](const File& f) { return f.name == name; })) return false;
  }
  for (const File& file : it->second) {
    const std::string change = changeIn(file);
    if (change.empty()) continue;
    std::fprintf(stderr, "tuv: %s: damaged (%s): making it again\n", (folder_ / file.name).string().c_str(),
                 change.c_str());
    return false;
  }
  return true;
}

std::vector<fs::path> FinishedOutputs::damaged() const {
  std::vector<fs::path> out;
  for (const auto& [marker, files] : frames_)
    for (const File& file : files)
      if (!changeIn(file).empty()) out.push_back(folder_ / file.name);
  return out;
}

std::vector<fs::path> damagedOutputsUnder(const fs::path& folder) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(folder, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->path().filename() == kRecordName) {
      const std::vector<fs::path> d = FinishedOutputs(it->path().parent_path()).damaged();
      out.insert(out.end(), d.begin(), d.end());
    }
  return out;
}

}  // namespace tuv
