// Checkpoints (host/nn/checkpoint.hpp): safetensors files that round-trip bit for bit, open in
// numpy with a plain reader, and are refused with one line when truncated or inconsistent.
#include <catch2/catch.hpp>

#include <cstring>
#include <random>

#include <nlohmann/json.hpp>

#include "host/core/errors.hpp"
#include "host/nn/checkpoint.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
Checkpoint sampleCheckpoint() {
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0, 1);
  Checkpoint c;
  for (const auto& [name, shape] : std::vector<std::pair<std::string, std::vector<int64_t>>>{
           {"g.conv0.weight", {4, 3, 3, 3}}, {"g.conv0.bias", {4}}, {"adam.step", {}}, {"empty", {0, 5}}}) {
    HostTensor t{shape, {}};
    t.data.resize(t.count());
    for (float& v : t.data) v = n(rng);
    c.tensors[name] = t;
  }
  c.tensors["g.conv0.bias"].data[1] = -0.0f;  // bits, not values: -0 stays -0
  c.metadata = {{"preset", "cpu"}, {"step", "1200"}};
  return c;
}

// A checkpoint's bytes with the header replaced (the data kept).
std::string withHeader(const std::string& bytes, const nlohmann::json& header) {
  uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  const std::string text = header.dump();
  std::string out(8, '\0');
  const uint64_t m = text.size();
  std::memcpy(out.data(), &m, 8);
  return out + text + bytes.substr(8 + n);
}

nlohmann::json headerOf(const std::string& bytes) {
  uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  return nlohmann::json::parse(bytes.substr(8, n));
}

void expectRefused(const fs::path& file, const std::string& bytes, const std::string& why) {
  writeFileAtomic(file, bytes);
  INFO(why);
  try {
    readCheckpoint(file);
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), Catch::StartsWith(file.string() + ": ") && Catch::Contains(why));
    CHECK(std::string(e.what()).find('\n') == std::string::npos);
  }
}
}  // namespace

TEST_CASE("checkpoint: write, read, the same bits, and the same bytes every time", "[nn][checkpoint]") {
  const fs::path dir = freshDir("checkpoint_roundtrip");
  const Checkpoint c = sampleCheckpoint();
  writeCheckpoint(dir / "a.safetensors", c);
  writeCheckpoint(dir / "b.safetensors", c);
  CHECK(readFile(dir / "a.safetensors") == readFile(dir / "b.safetensors"));
  const Checkpoint back = readCheckpoint(dir / "a.safetensors");
  CHECK(back.metadata == c.metadata);
  REQUIRE(back.tensors.size() == c.tensors.size());
  for (const auto& [name, t] : c.tensors) {
    INFO(name);
    const HostTensor& u = back.tensors.at(name);
    CHECK(u.shape == t.shape);
    REQUIRE(u.data.size() == t.data.size());
    // Not memcmp on "empty": its data() may be null, which memcmp may not be given (UBSan).
    if (!t.data.empty()) CHECK(std::memcmp(u.data.data(), t.data.data(), t.data.size() * sizeof(float)) == 0);
  }
  // The header is 8-byte aligned JSON, as the safetensors library writes it.
  const std::string bytes = readFile(dir / "a.safetensors");
  uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  CHECK(n % 8 == 0);
  CHECK(headerOf(bytes)["g.conv0.weight"]["dtype"] == "F32");
}

TEST_CASE("checkpoint: numpy opens it with a plain reader", "[nn][checkpoint]") {
  if (std::system("/usr/bin/python3 -c 'import numpy' 2>/dev/null") != 0) {
    WARN("skipped: /usr/bin/python3 has no numpy (apt-get install python3-numpy)");
    return;
  }
  const fs::path dir = freshDir("checkpoint_numpy");
  const Checkpoint c = sampleCheckpoint();
  writeCheckpoint(dir / "c.safetensors", c);
  // The reader a Python user writes from the format's description: no safetensors package.
  writeFileAtomic(dir / "read.py",
                  "import json, struct, sys, numpy as np\n"
                  "b = open(sys.argv[1], 'rb').read()\n"
                  "n = struct.unpack('<Q', b[:8])[0]\n"
                  "h = json.loads(b[8:8 + n])\n"
                  "meta = h.pop('__metadata__')\n"
                  "for k in sorted(h):\n"
                  "    s, e = h[k]['data_offsets']\n"
                  "    a = np.frombuffer(b[8 + n + s:8 + n + e], dtype='<f4').reshape(h[k]['shape'])\n"
                  "    print(k, a.shape, repr(float(a.sum())) if a.size else 'empty')\n"
                  "print(meta['preset'], meta['step'])\n");
  const CommandResult r =
      runShell("/usr/bin/python3 " + (dir / "read.py").string() + " " + (dir / "c.safetensors").string());
  INFO(r.output);
  REQUIRE(r.exitCode == 0);
  for (const auto& [name, t] : c.tensors) {
    std::string shape = "(";
    for (size_t i = 0; i < t.shape.size(); ++i)
      shape += std::to_string(t.shape[i]) + (t.shape.size() == 1 ? "," : i + 1 < t.shape.size() ? ", " : "");
    CHECK_THAT(r.output, Catch::Contains(name + " " + shape + ")"));
  }
  CHECK_THAT(r.output, Catch::Contains("cpu 1200"));
}

TEST_CASE("checkpoint: truncated, inconsistent or foreign files are refused, naming the problem",
          "[nn][checkpoint][bad-input]") {
  const fs::path dir = freshDir("checkpoint_bad");
  const fs::path file = dir / "bad.safetensors";
  writeCheckpoint(dir / "good.safetensors", sampleCheckpoint());
  const std::string good = readFile(dir / "good.safetensors");
  // Cut anywhere: always refused.
  for (size_t cut : {size_t(0), size_t(5), size_t(8), size_t(20), good.size() / 2, good.size() - 4, good.size() - 1})
    expectRefused(file, good.substr(0, cut), cut < 8 ? "shorter than" : "truncated");
  expectRefused(file, good + "xxxx", "truncated or padded");
  expectRefused(file, std::string(8, '\xff') + good.substr(8), "truncated or not a checkpoint");
  expectRefused(file, withHeader(good, nlohmann::json::array()), "not a JSON object");
  std::string notJson = good;
  notJson[9] = '#';
  expectRefused(file, notJson, "not JSON");
  nlohmann::json h = headerOf(good);
  auto edited = [&](const std::string& name, const std::string& field, const nlohmann::json& value) {
    nlohmann::json e = h;
    e[name][field] = value;
    return withHeader(good, e);
  };
  expectRefused(file, edited("g.conv0.bias", "dtype", "F16"), "dtype \"F16\" is not supported");
  expectRefused(file, edited("g.conv0.bias", "shape", {5}), "needs 20 bytes");
  expectRefused(file, edited("g.conv0.bias", "shape", {-4}), "not a list of sizes");
  expectRefused(file, edited("g.conv0.bias", "shape", {uint64_t(1) << 62}), "larger than the file");
  expectRefused(file, edited("g.conv0.bias", "data_offsets", {0, 16}), "overlaps another or leaves a gap");
  expectRefused(file, edited("g.conv0.bias", "data_offsets", {1u << 30, (1u << 30) + 16}), "lie outside");
  expectRefused(file, edited("__metadata__", "step", 1200), "metadata 'step' is not text");
  nlohmann::json missing = h;
  missing["g.conv0.bias"].erase("data_offsets");
  expectRefused(file, withHeader(good, missing), "needs dtype, shape and data_offsets");
  CHECK_THROWS_AS(readCheckpoint(dir / "nowhere.safetensors"), InputError);
}

TEST_CASE("checkpoint: a model refuses one of another shape, naming the tensor", "[nn][checkpoint][bad-input]") {
  const Checkpoint c = sampleCheckpoint();
  std::map<std::string, std::vector<int64_t>> expected;
  for (const auto& [name, t] : c.tensors) expected[name] = t.shape;
  CHECK_NOTHROW(checkCheckpointShapes("m.safetensors", c, expected));
  expected["g.conv0.weight"] = {4, 3, 7, 7};
  CHECK_THROWS_WITH(checkCheckpointShapes("m.safetensors", c, expected),
                    Catch::Contains("'g.conv0.weight' is [4, 3, 3, 3], the model needs [4, 3, 7, 7]"));
  expected.erase("g.conv0.weight");
  CHECK_THROWS_WITH(checkCheckpointShapes("m.safetensors", c, expected), Catch::Contains("does not know"));
  expected = {{"d.conv0.weight", {1}}};
  CHECK_THROWS_WITH(checkCheckpointShapes("m.safetensors", c, expected),
                    Catch::Contains("has no tensor 'd.conv0.weight'"));
  // Writing refuses a tensor whose data does not fill its shape.
  Checkpoint wrong = c;
  wrong.tensors["g.conv0.bias"].data.pop_back();
  CHECK_THROWS_AS(writeCheckpoint(freshDir("checkpoint_wrong") / "w.safetensors", wrong), Error);
}

}  // namespace tuv::test
