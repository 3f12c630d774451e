#include "host/core/files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "host/core/errors.hpp"

namespace tuv {

bool naturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // Compare digit runs by value: skip leading zeros, then length, then digits.
      size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      if (ie - i != je - j) return ie - i < je - j;  // "01" after "1": fewer zeros first
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

void naturalSort(std::vector<fs::path>& paths) {
  std::sort(paths.begin(), paths.end(), [](const fs::path& x, const fs::path& y) {
    return naturalLess(x.filename().string(), y.filename().string());
  });
}

std::string lowerExtension(const fs::path& path) {
  std::string e = path.extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

fs::path absoluteNormal(const fs::path& path) { return fs::absolute(path).lexically_normal(); }

std::string frameKey(const fs::path& path) {
  std::string stem = path.stem().string();
  for (const char* suffix : {"_IUV", "_iuv"}) {
    const size_t n = std::char_traits<char>::length(suffix);
    if (stem.size() > n && stem.compare(stem.size() - n, n, suffix) == 0) return stem.substr(0, stem.size() - n);
  }
  return stem;
}

namespace {
// A temporary is named .tuv-tmp-<pid>~<host>~<file>: shards of one job may write into one
// folder at once (from several machines sharing it), so a temporary is only stale when its
// writer, on this machine, has ended.
const std::string kTempPrefix = ".tuv-tmp-";

std::string hostName() {
  char name[256] = {0};
  if (gethostname(name, sizeof name - 1) != 0) return "unknown";
  std::string h = std::string(name).substr(0, 32);  // names stay well under the 255-byte limit
  for (char& c : h)
    if (c == '~' || c == '/') c = '_';
  return h;
}

// Whether the temporary `path` may still be written to by a running process. Another machine's
// is presumed running unless untouched for a day.
bool inFlight(const fs::path& path) {
  const std::string name = path.filename().string();
  const size_t pidEnd = name.find('~', kTempPrefix.size());
  if (pidEnd == std::string::npos) return false;  // an older build's name: stale
  const size_t hostEnd = name.find('~', pidEnd + 1);
  if (hostEnd == std::string::npos) return false;
  if (name.compare(pidEnd + 1, hostEnd - pidEnd - 1, hostName()) != 0) {
    std::error_code ec;
    const auto touched = fs::last_write_time(path, ec);
    return !ec && fs::file_time_type::clock::now() - touched < std::chrono::hours(24);
  }
  const pid_t pid = static_cast<pid_t>(std::atol(name.substr(kTempPrefix.size(), pidEnd - kTempPrefix.size()).c_str()));
  return pid > 0 && (::kill(pid, 0) == 0 || errno == EPERM);
}
}  // namespace

fs::path temporaryFor(const fs::path& path) {
  // Keep the extension: OpenCV picks the encoder from it.
  return path.parent_path() /
         (kTempPrefix + std::to_string(::getpid()) + "~" + hostName() + "~" + path.filename().string());
}

void renameIntoPlace(const fs::path& tmp, const fs::path& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path.string(), "cannot write: " + ec.message());
  }
}

void writeFileAtomic(const fs::path& path, const std::string& bytes) {
  const fs::path tmp = temporaryFor(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw InputError(path.string(), "cannot write file");
    }
  }
  renameIntoPlace(tmp, path);
}

void writeImageAtomic(const fs::path& path, const cv::Mat& image) {
  const fs::path tmp = temporaryFor(path);
  bool ok = false;
  try {
    ok = cv::imwrite(tmp.string(), image);
  } catch (const cv::Exception& e) {
    ok = false;
  }
  if (!ok) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(path.string(), "cannot write image");
  }
  renameIntoPlace(tmp, path);
}

void removeStaleTemporaries(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(kTempPrefix, 0) == 0 && !inFlight(entry.path())) fs::remove(entry.path(), ec);
  }
}

void makeOutputFolder(const fs::path& folder) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw InputError(folder.string(), "cannot create folder: " + ec.message());
  removeStaleTemporaries(folder);
}

namespace {
// Whether `inner` is `outer` or lies under it (both resolved).
bool within(const fs::path& inner, const fs::path& outer) {
  const fs::path rel = inner.lexically_relative(outer);
  return !rel.empty() && *rel.begin() != "..";
}

fs::path resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p), ec);
  if (ec) r = absoluteNormal(p);
  return r.has_filename() ? r : r.parent_path();  // "dir/" is "dir"
}
}  // namespace

void refuseOutputsOverInputs(const std::vector<NamedPath>& outputs, const std::vector<NamedPath>& inputs) {
  for (const NamedPath& out : outputs) {
    if (out.path.empty()) continue;
    const fs::path o = resolved(out.path);
    for (const NamedPath& in : inputs) {
      if (in.path.empty()) continue;
      const fs::path i = resolved(in.path);
      const char* how = o == i ? " is " : within(o, i) ? " lies inside " : within(i, o) ? " holds " : nullptr;
      if (how)
        throw UsageError(out.name + " " + out.path.string() + how + in.name + " " + in.path.string() +
                         ": the outputs would overwrite the input; write them elsewhere");
    }
  }
}

uint64_t fnv1a64(const void* data, size_t size, uint64_t seed) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint64_t h = seed;
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

uint64_t fnv1a64(const std::string& s, uint64_t seed) { return fnv1a64(s.data(), s.size(), seed); }

std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string readFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), fs::exists(path) ? "cannot read file" : "no such file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<fs::path> ownFiles(const fs::path& p, const std::string& leftOut) {
  std::error_code ec;
  if (p.empty()) return {};
  if (!fs::is_directory(p, ec)) return {p};
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(p, ec))
    if (e.is_regular_file() && (leftOut.empty() || e.path().filename().string().rfind(leftOut, 0) != 0))
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::string fingerprint(const fs::path& p) {
  std::ostringstream s;
  std::error_code ec;
  for (const fs::path& f : ownFiles(p, ".tuv-writers.lock"))
    s << f.filename().string() << ':' << fs::file_size(f, ec) << ':'
      << fs::last_write_time(f, ec).time_since_epoch().count() << ';';
  return s.str();
}

FileLock::FileLock(const fs::path& file, Mode mode) : FileLock(file, mode, true) {}

FileLock::FileLock(const fs::path& file, Mode mode, bool wait) {
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(file.string(), std::string("cannot open lock file: ") + std::strerror(errno));
  const int operation = (mode == Mode::Shared ? LOCK_SH : LOCK_EX) | (wait ? 0 : LOCK_NB);
  while (::flock(fd_, operation) != 0) {
    if (errno == EINTR) continue;
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    if (!wait && e == EWOULDBLOCK) return;
    throw InputError(file.string(), std::string("cannot lock: ") + std::strerror(e));
  }
}

FileLock FileLock::ifFree(const fs::path& file, Mode mode) { return FileLock(file, mode, false); }

FileLock FileLock::ifFreeOr(const fs::path& file, Mode mode, const std::string& refusal) {
  FileLock lock(file, mode, false);
  if (!lock.held()) throw UsageError(refusal);
  return lock;
}

void FileLock::share() {
  while (fd_ >= 0 && ::flock(fd_, LOCK_SH) != 0)
    if (errno != EINTR) throw Error(std::string("cannot share a lock: ") + std::strerror(errno));
}

FileLock::FileLock(FileLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }

FileLock& FileLock::operator=(FileLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);  // closing releases the lock
}

ScratchFolder::ScratchFolder(const std::string& prefix) {
  // mkdtemp: a name nobody can guess, made atomically with mode 0700 (never an existing folder,
  // never one reached through a link), so no other user can put a script or a link in it.
  std::string name = (fs::temp_directory_path() / (prefix + "-XXXXXX")).string();
  if (::mkdtemp(name.data()) == nullptr)
    throw Error("cannot make a private temporary folder " + name + ": " + std::strerror(errno));
  path = name;
}

ScratchFolder::~ScratchFolder() {
  std::error_code ignored;
  fs::remove_all(path, ignored);
}

}  // namespace tuv
