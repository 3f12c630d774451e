#include "host/nn/checkpoint.hpp"

#include <cstring>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
constexpr uint64_t kMaxHeader = 100u << 20;  // the safetensors limit: 100 MB of header

bool littleEndian() {
  const uint16_t one = 1;
  uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

std::string shapeText(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// One header entry checked against the data buffer; its shape and byte range.
struct Entry {
  std::string name;
  std::vector<int64_t> shape;
  uint64_t begin = 0, end = 0;
};

Entry parseEntry(const std::string& name, const nlohmann::json& e, uint64_t buffer, const std::string& file) {
  auto bad = [&](const std::string& why) { return InputError(file, "tensor '" + name + "': " + why); };
  if (!e.is_object() || !e.contains("dtype") || !e.contains("shape") || !e.contains("data_offsets"))
    throw bad("needs dtype, shape and data_offsets");
  if (e["dtype"] != "F32") throw bad("dtype " + e["dtype"].dump() + " is not supported (only F32)");
  Entry out{name, {}, 0, 0};
  uint64_t count = 1;
  if (!e["shape"].is_array()) throw bad("shape is not a list");
  for (const auto& d : e["shape"]) {
    if (!d.is_number_unsigned()) throw bad("shape " + e["shape"].dump() + " is not a list of sizes");
    const uint64_t n = d.get<uint64_t>();
    if (n != 0 && count > (buffer / 4) / n)
      throw bad("shape " + e["shape"].dump() + " is larger than the file (truncated?)");
    count *= n;
    out.shape.push_back(static_cast<int64_t>(n));
  }
  const auto& o = e["data_offsets"];
  if (!o.is_array() || o.size() != 2 || !o[0].is_number_unsigned() || !o[1].is_number_unsigned())
    throw bad("data_offsets is not [begin, end]");
  out.begin = o[0].get<uint64_t>();
  out.end = o[1].get<uint64_t>();
  if (out.begin > out.end || out.end > buffer)
    throw bad("data_offsets " + o.dump() + " lie outside the " + std::to_string(buffer) +
              " bytes of data (truncated?)");
  if (out.end - out.begin != count * 4)
    throw bad("shape " + shapeText(out.shape) + " needs " + std::to_string(count * 4) + " bytes, data_offsets give " +
              std::to_string(out.end - out.begin));
  return out;
}
}  // namespace

size_t HostTensor::count() const {
  size_t n = 1;
  for (int64_t d : shape) n *= static_cast<size_t>(d);
  return n;
}

void writeCheckpoint(const fs::path& path, const Checkpoint& c) {
  if (!littleEndian()) throw Error("checkpoints are little-endian; this machine is not");
  nlohmann::json header = nlohmann::json::object();
  uint64_t offset = 0;
  for (const auto& [name, t] : c.tensors) {
    if (name.empty() || name == "__metadata__") throw Error("checkpoint: a tensor may not be named '" + name + "'");
    for (int64_t d : t.shape)
      if (d < 0) throw Error("checkpoint: tensor '" + name + "' has a negative size");
    if (t.data.size() != t.count())
      throw Error("checkpoint: tensor '" + name + "' holds " + std::to_string(t.data.size()) + " values for shape " +
                  shapeText(t.shape));
    const uint64_t bytes = t.data.size() * sizeof(float);
    header[name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
  }
  if (!c.metadata.empty()) header["__metadata__"] = c.metadata;
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // the data starts 8-byte aligned, as safetensors writes it
  std::string bytes(8, '\0');
  const uint64_t n = text.size();
  std::memcpy(bytes.data(), &n, 8);
  bytes += text;
  for (const auto& [name, t] : c.tensors)
    bytes.append(reinterpret_cast<const char*>(t.data.data()), t.data.size() * sizeof(float));
  writeFileAtomic(path, bytes);
}

Checkpoint readCheckpoint(const fs::path& path) {
  if (!littleEndian()) throw Error("checkpoints are little-endian; this machine is not");
  const std::string file = path.string();
  const std::string bytes = readFile(path);
  if (bytes.size() < 8) throw InputError(file, "not a checkpoint (shorter than its 8-byte header length)");
  uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  if (n > kMaxHeader || n > bytes.size() - 8)
    throw InputError(file, "truncated or not a checkpoint (header of " + std::to_string(n) + " bytes, file of " +
                               std::to_string(bytes.size()) + ")");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + static_cast<std::ptrdiff_t>(n));
  } catch (const nlohmann::json::exception&) {
    throw InputError(file, "not a checkpoint (its header is not JSON)");
  }
  if (!header.is_object()) throw InputError(file, "not a checkpoint (its header is not a JSON object)");
  const uint64_t buffer = bytes.size() - 8 - n;
  Checkpoint c;
  std::vector<Entry> entries;
  for (auto it = header.begin(); it != header.end(); ++it) {
    if (it.key() == "__metadata__") {
      if (!it.value().is_object()) throw InputError(file, "__metadata__ is not an object");
      for (auto m = it.value().begin(); m != it.value().end(); ++m) {
        if (!m.value().is_string()) throw InputError(file, "metadata '" + m.key() + "' is not text");
        c.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    entries.push_back(parseEntry(it.key(), it.value(), buffer, file));
  }
  // The tensors tile the data exactly, without gaps or overlaps (as safetensors requires).
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.begin < b.begin; });
  uint64_t at = 0;
  for (const Entry& e : entries) {
    if (e.begin != at) throw InputError(file, "tensor '" + e.name + "' overlaps another or leaves a gap before it");
    at = e.end;
  }
  if (at != buffer)
    throw InputError(file, "truncated or padded: the tensors hold " + std::to_string(at) + " bytes, the file " +
                               std::to_string(buffer));
  const char* data = bytes.data() + 8 + n;
  for (const Entry& e : entries) {
    HostTensor t{e.shape, std::vector<float>((e.end - e.begin) / 4)};
    if (!t.data.empty()) std::memcpy(t.data.data(), data + e.begin, e.end - e.begin);
    c.tensors[e.name] = std::move(t);
  }
  return c;
}

void checkCheckpointShapes(const fs::path& file, const Checkpoint& c,
                           const std::map<std::string, std::vector<int64_t>>& expected) {
  for (const auto& [name, shape] : expected) {
    const auto it = c.tensors.find(name);
    if (it == c.tensors.end())
      throw InputError(file.string(), "has no tensor '" + name + "' (a checkpoint of another model?)");
    if (it->second.shape != shape)
      throw InputError(file.string(), "tensor '" + name + "' is " + shapeText(it->second.shape) + ", the model needs " +
                                          shapeText(shape) + " (another preset or tile size?)");
  }
  for (const auto& [name, t] : c.tensors)
    if (!expected.count(name)) throw InputError(file.string(), "has a tensor '" + name + "' the model does not know");
}

}  // namespace tuv
