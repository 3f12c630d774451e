#include "host/runtime/tuning.hpp"

#include <algorithm>
#include <mutex>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/core/files.hpp"

namespace tuv {

namespace {
std::mutex mutex;
std::map<std::string, TuningDatabase> loaded;  // by file
std::map<std::string, TunedValues> overrides;  // by family

std::string join(const std::vector<long>& values) {
  std::string s;
  for (long v : values) s += (s.empty() ? "" : ", ") + std::to_string(v);
  return s;
}
}  // namespace

std::string tuningKey(const DeviceInfo& device) { return "tuning/1\x1f" + program_cache::deviceIdentity(device); }

std::string tuningFile(const DeviceInfo& device) { return program_cache::sideFile("tuning", tuningKey(device)); }

TuningDatabase readTuning(const DeviceInfo& device) {
  const std::string file = tuningFile(device);
  if (file.empty()) return {};
  std::lock_guard<std::mutex> lock(mutex);
  const auto it = loaded.find(file);
  if (it != loaded.end()) return it->second;
  TuningDatabase db = fs::exists(file) ? parseTuning(readFile(file), tuningKey(device), file) : TuningDatabase{};
  loaded[file] = db;
  return db;
}

void writeTuning(const DeviceInfo& device, const TuningDatabase& database) {
  const std::string file = tuningFile(device);
  if (file.empty()) throw UsageError("the tuning database lives in the kernel cache, and TUV_CACHE_DIR=off");
  fs::create_directories(fs::path(file).parent_path());
  writeFileAtomic(file, tuningJson(database, tuningKey(device)));
  std::lock_guard<std::mutex> lock(mutex);
  loaded[file] = database;
}

TunedValues tunedValues(const DeviceInfo& device, const TunableFamily& family) {
  {
    std::lock_guard<std::mutex> lock(mutex);
    const auto o = overrides.find(family.name);
    if (o != overrides.end()) return o->second;
  }
  const TuningDatabase db = readTuning(device);
  const auto entry = db.find(family.name);
  TunedValues values;
  for (const TuningParameter& p : family.parameters) {
    long v = p.defaultValue;
    if (entry != db.end() && entry->second.count(p.name)) v = entry->second.at(p.name);
    if (std::find(p.candidates.begin(), p.candidates.end(), v) == p.candidates.end())
      throw InputError(tuningFile(device), family.name + "." + p.name + " = " + std::to_string(v) + " is not one of " +
                                               join(p.candidates) + " (tuv bench --tune makes the file again)");
    values[p.name] = v;
  }
  return values;
}

std::string tuningJson(const TuningDatabase& database, const std::string& key) {
  nlohmann::json families = nlohmann::json::object();
  for (const auto& [family, values] : database)
    for (const auto& [name, value] : values) families[family][name] = value;
  return nlohmann::json{{"key", key}, {"families", families}}.dump(1) + "\n";
}

TuningDatabase parseTuning(const std::string& text, const std::string& key, const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw InputError(file, "not JSON (delete it, or make it again with tuv bench --tune)");
  }
  if (!j.is_object() || !j.contains("key") || j["key"] != key)
    throw InputError(file, "not the tuning database of this device");
  if (!j.contains("families") || !j["families"].is_object()) throw InputError(file, "\"families\" must be an object");
  TuningDatabase db;
  for (const auto& [family, values] : j["families"].items()) {
    if (!values.is_object()) throw InputError(file, family + ": must be an object of parameter values");
    for (const auto& [name, value] : values.items()) {
      if (!value.is_number_integer()) throw InputError(file, family + "." + name + ": not an integer");
      db[family][name] = value.get<long>();
    }
  }
  return db;
}

TuningOverride::TuningOverride(const std::string& family, const TunedValues& values) : family_(family) {
  std::lock_guard<std::mutex> lock(mutex);
  overrides[family] = values;
}

TuningOverride::~TuningOverride() {
  std::lock_guard<std::mutex> lock(mutex);
  overrides.erase(family_);
}

}  // namespace tuv
