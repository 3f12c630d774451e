// Parameters are declared once (host/core/params.hpp): these tests walk `tuv run`'s table and
// check that every key's flag on the commands, --set and the JSON config accept and refuse the
// same values, and that validate() refuses what they refuse.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <optional>

#include "cli/commands.hpp"
#include "host/core/errors.hpp"
#include "host/pipeline/run_config.hpp"
#include "tests/helpers.hpp"

namespace tuv::test {

namespace {
// Which commands have a key's flag, with the arguments they require.
const std::map<std::string, std::vector<std::string>>& commandArgs() {
  static const std::map<std::string, std::vector<std::string>> args{
      {"extend", {"--frames", "f", "--iuv", "i", "--out", "o"}},
      {"optimize", {"--frames", "f", "--iuv", "i", "--out", "o"}},
      {"relocate", {"--frames", "f", "--iuv", "i", "--out", "o"}},
      {"texture", {"--frames", "f", "--iuv", "i", "--out", "o"}},
      {"eval", {"--frames", "f", "--out", "o"}},
      {"synth", {"--out", "o"}},
      {"render", {"--iuv", "i", "--texture", "t", "--out", "o"}},
      {"train", {"--run", "r", "--out", "o"}},
      {"infer", {"--model", "m", "--iuv", "i", "--out", "o"}},
      {"tryon", {"--model", "m", "--iuv", "i", "--texture", "t", "--out", "o"}},
      {"import", {"densepose", "d", "--frames", "f", "--out", "o"}},
      {"run", {"--out", "o"}}};
  return args;
}

std::vector<std::string> commandsOf(const std::string& key) {
  if (key.rfind("input.", 0) == 0) {
    if (key == "input.masks" || key == "input.background" || key == "input.black_is_background")
      return {"extend", "optimize", "relocate", "texture", "eval", "run"};
    return {};  // input.frames, input.iuv, input.synth: plain options of `tuv run`
  }
  if (key == "tile") return {"extend", "optimize", "relocate", "texture", "eval", "synth"};
  if (key == "report.fps") return {"eval", "render", "tryon"};
  if (key.rfind("report.", 0) == 0) return {};                      // the report's files: plain path options
  if (key == "train.enabled" || key == "infer.enabled") return {};  // `tuv run`'s stage switches
  if (key.rfind("infer.", 0) == 0) return {"infer", "tryon"};       // tryon runs G as infer does
  return {key.substr(0, key.find('.'))};  // synth.*, extend.*, optimize.*, relocate.*, train.*
}

// Parses `tuv COMMAND ARGS...` in-process: true when the flags are accepted.
bool cliAccepts(const std::string& command, const std::vector<std::string>& extra) {
  CLI::App root;
  using Add = cli::Command (*)(CLI::App&);
  static const std::map<std::string, Add> add{
      {"extend", cli::addExtendCommand},   {"optimize", cli::addOptimizeCommand}, {"relocate", cli::addRelocateCommand},
      {"texture", cli::addTextureCommand}, {"eval", cli::addEvalCommand},         {"synth", cli::addSynthCommand},
      {"render", cli::addRenderCommand},   {"run", cli::addRunCommand},           {"train", cli::addTrainCommand},
      {"infer", cli::addInferCommand},     {"import", cli::addImportCommand},     {"tryon", cli::addTryonCommand}};
  const cli::Command keep = add.at(command)(root);  // owns the flags' storage
  std::vector<std::string> argv{command};
  for (const auto& a : commandArgs().at(command)) argv.push_back(a);
  for (const auto& a : extra) argv.push_back(a);
  std::reverse(argv.begin(), argv.end());  // CLI11 takes a reversed vector
  try {
    root.parse(argv);
    return true;
  } catch (const std::exception& e) {
    UNSCOPED_INFO("refused: " << e.what());
    return false;
  }
}

// Values to try for a parameter, as typed: inside and at the edges of its range, just outside,
// non-finite, of another type.
std::vector<std::string> probesOf(const Param& p) {
  switch (p.kind()) {
    case Param::Kind::Boolean:
      return {"true", "false", "yes", "2"};
    case Param::Kind::Path:
      return {"some/folder"};
    case Param::Kind::Text:
      if (p.valuesText().empty())
        return {"anything"};
      else {
        std::vector<std::string> v{"bogus", ""};
        std::string choices = p.valuesText();
        for (size_t at = 0; at != std::string::npos;) {
          const size_t bar = choices.find(" | ", at);
          v.push_back(choices.substr(at, bar == std::string::npos ? bar : bar - at));
          at = bar == std::string::npos ? bar : bar + 3;
        }
        return v;
      }
    default:
      break;
  }
  std::vector<std::string> v{p.value().dump(), "nan", "inf", "-inf", "1e999", "abc", "0.5", "-1", "0", "1", "1e3"};
  // The range's edges and one step past them, read back from its description.
  const std::string r = p.valuesText();
  auto push = [&](double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    v.push_back(buf);
  };
  const size_t dots = r.find("..");
  if (dots != std::string::npos) {
    const double lo = std::stod(r.substr(0, dots)), hi = std::stod(r.substr(dots + 2));
    for (double x : {lo, hi, lo - 1, hi + 1, lo - 0.5, hi + 0.5}) push(x);
  } else if (r.rfind(">= ", 0) == 0 || r.rfind("> ", 0) == 0) {
    const double lo = std::stod(r.substr(r.find(' ') + 1));
    for (double x : {lo, lo - 1, lo + 1, lo - 1e-9}) push(x);
  }
  return v;
}

// The probe as a JSON config value: a number when it reads as JSON, else a string.
std::optional<nlohmann::json> asJson(const Param& p, const std::string& text) {
  if (p.kind() == Param::Kind::Text || p.kind() == Param::Kind::Path) return nlohmann::json(text);
  try {
    const nlohmann::json v = nlohmann::json::parse(text);
    if (v.is_number() && !std::isfinite(v.get<double>())) return std::nullopt;  // not JSON
    return v;
  } catch (const std::exception&) {
    return std::nullopt;  // nan, inf, abc: JSON cannot hold them (the config then holds a string)
  }
}

bool setAccepts(const std::string& key, const std::string& text) {
  RunConfig c;
  try {
    setRunConfigValue(key + "=" + text, c);
    return true;
  } catch (const UsageError&) {
    return false;
  }
}

bool jsonAccepts(const std::string& key, const nlohmann::json& value, const fs::path& dir) {
  // "optimize.steps" -> {"optimize": {"steps": value}}; "tile" -> {"tile": value}
  const size_t dot = key.find('.');
  const nlohmann::json j = dot == std::string::npos
                               ? nlohmann::json{{key, value}}
                               : nlohmann::json{{key.substr(0, dot), {{key.substr(dot + 1), value}}}};
  writeFileAtomic(dir / "run.json", j.dump());
  RunConfig c;
  try {
    loadRunConfig(dir / "run.json", c);
    return true;
  } catch (const UsageError&) {
    return false;
  }
}
}  // namespace

TEST_CASE("every parameter: its flags, --set and the JSON config accept and refuse the same values", "[params]") {
  const fs::path dir = freshDir("params_walk");
  RunConfig config;
  ParamTable table;
  config.declare(table);
  size_t checked = 0;
  for (const Param& p : table.params()) {
    for (const std::string& text : probesOf(p)) {
      INFO(p.key() << " = '" << text << "'");
      const bool set = setAccepts(p.key(), text);
      if (const auto json = asJson(p, text)) CHECK(jsonAccepts(p.key(), *json, dir) == set);
      for (const std::string& command : commandsOf(p.key())) {
        INFO("tuv " << command << " " << p.flag());
        if (p.kind() == Param::Kind::Boolean) continue;  // a switch: below
        CHECK(cliAccepts(command, {p.flag(), text}) == set);
        ++checked;
      }
      if (set && p.kind() != Param::Kind::Path) {
        // What is accepted is in range: validate() agrees.
        RunConfig c;
        setRunConfigValue(p.key() + "=" + text, c);
        ParamTable t;
        c.declare(t);
        CHECK_NOTHROW(t.validate());
      }
    }
    if (p.kind() == Param::Kind::Boolean)
      for (const std::string& command : commandsOf(p.key())) CHECK(cliAccepts(command, {p.flag()}));
  }
  CHECK(checked > 500);  // the walk reached the commands
}

TEST_CASE("refused values: NaN, inf, out of range and other types, each named", "[params][bad-input]") {
  RunConfig c;
  CHECK_THROWS_WITH(setRunConfigValue("optimize.alpha1=nan", c), Catch::Contains("optimize.alpha1 must be"));
  CHECK_THROWS_WITH(setRunConfigValue("optimize.rate=inf", c), Catch::Contains("not 'inf'"));
  CHECK_THROWS_WITH(setRunConfigValue("optimize.alpha1=-100", c), Catch::Contains("0..1000000000, not '-100'"));
  CHECK_THROWS_WITH(setRunConfigValue("optimize.loss_every=0", c), Catch::Contains("1..1000000"));
  CHECK_THROWS_WITH(setRunConfigValue("optimize.steps=2.5", c), Catch::Contains("must be an integer"));
  CHECK_THROWS_WITH(setRunConfigValue("tile=0", c), Catch::Contains("tile must be 8..2048"));
  CHECK_THROWS_WITH(setRunConfigValue("relocate.flow=lk", c), Catch::Contains("must be farneback or dis, not 'lk'"));
  CHECK_THROWS_WITH(setRunConfigValue("extend.free_texels=100000", c), Catch::Contains("0..256"));
  CHECK_THROWS_WITH(setRunConfigValue("relocate.smoothing=1000", c), Catch::Contains("0..50"));
  CHECK_FALSE(cliAccepts("optimize", {"--alpha1", "nan"}));
  CHECK_FALSE(cliAccepts("optimize", {"--image-weight", "nan"}));
  CHECK_FALSE(cliAccepts("render", {"--tile", "-1"}));
  // Seeds take the whole 64-bit range; an integer too large for its type is out of range, as typed.
  CHECK(cliAccepts("synth", {"--seed", "18446744073709551615"}));
  CHECK_THROWS_WITH(setRunConfigValue("optimize.steps=99999999999999999999", c),
                    Catch::Contains("1..1000000, not '99999999999999999999'"));
  // A value set in code (not parsed) is caught by validate(), naming the key.
  c = RunConfig{};
  c.optimize.params.weights.alpha2 = INFINITY;
  CHECK_THROWS_WITH(validateOptions(c), Catch::StartsWith("optimize.alpha2 must be"));
  OptimizeParams o;
  o.rate = -1;
  CHECK_THROWS_WITH(o.validate(), Catch::StartsWith("rate must be"));
}

TEST_CASE("the table gives each flag its name, default and range once", "[params]") {
  RunConfig config;
  ParamTable table;
  config.declare(table);
  const Param* freeTexels = table.find("extend.free_texels");
  REQUIRE(freeTexels);
  CHECK(freeTexels->flag() == "--free-texels");
  CHECK(freeTexels->value() == 16);
  CHECK(table.find("relocate.fill")->flag() == "--no-fill");  // on by default
  CHECK(table.find("relocate.independent")->flag() == "--independent");
  const std::string ref = table.reference();
  CHECK_THAT(ref, Catch::Contains("optimize.levels") && Catch::Contains("default 1 (1..8)"));
  // A key added after run folders existed stays out of the stage keys at its default.
  CHECK_FALSE(table.keyValues({"extend."}).contains("extend.layout"));
  CHECK(table.values({"extend."}).at("extend.layout") == "densepose");  // the values themselves: all
  config.extend.params.singleChart = true;
  CHECK(table.keyValues({"extend."}).at("extend.layout") == "single");
  // Declared on a config that is not the defaults, the same.
  ParamTable onSingle;
  config.declare(onSingle);
  CHECK(onSingle.keyValues({"extend."}).at("extend.layout") == "single");
  config.extend.params.singleChart = false;
  CHECK_FALSE(onSingle.keyValues({"extend."}).contains("extend.layout"));
  CHECK_FALSE(onSingle.keyValues({"train."}).contains("train.input"));  // the newer train keys too
  CHECK_FALSE(onSingle.keyValues({"train."}).contains("train.slope"));
  // Keys are unique.
  std::set<std::string> keys;
  for (const Param& p : table.params()) CHECK(keys.insert(p.key()).second);
}

}  // namespace tuv::test
