#pragma once
// Parameters declared once. An options struct (ExtendParams, OptimizeParams, ...) keeps each
// parameter's default as its member's initial value, and its declare() lists the parameters
// with their key, help and range, written there and nowhere else. The table declare() builds
// feeds everything that reads or shows a parameter: the JSON config and --set of `tuv run`, the
// command-line flags, --help, the stage keys and validate(). All of them parse and check a value
// the same way, so they accept and refuse the same values (tests/core/test_params.cpp walks the
// tables to check that).
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/core/files.hpp"

namespace tuv {

// The values a number may take. Non-finite numbers (NaN, inf) are always refused.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool minExcluded = false;  // "> min" rather than ">= min"

  static Range atLeast(double min) { return {min}; }
  static Range above(double min) { return {min, std::numeric_limits<double>::infinity(), true}; }
  static Range between(double min, double max) { return {min, max}; }
  bool contains(double v) const;
  std::string describe() const;  // ">= 1", "> 0", "1..20"; "" for any finite number
};

class Param {
 public:
  enum class Kind { Integer, Unsigned, Number, Boolean, Text, Path };

  const std::string& key() const { return key_; }    // dotted: "optimize.steps", "tile"
  const std::string& name() const { return name_; }  // in its section: "steps"
  // The command-line flag: "--" + name with '_' as '-' ("--free-texels"); a boolean that is on
  // by default is switched off by "--no-" + name. A command may give it another flag name
  // (ParamTable::setFlag) where the plain one would clash with one of its own.
  std::string flag() const;
  const std::string& help() const { return help_; }
  Kind kind() const { return kind_; }
  bool defaultsOn() const { return kind_ == Kind::Boolean && value().get<bool>(); }
  std::string typeName() const;    // "an integer", "a number", ...
  std::string valuesText() const;  // what is accepted: ">= 1", "adam | gd", "" for anything of its type

  nlohmann::json value() const { return get_(); }
  // A parameter added to a stage after run folders were made with it: stage keys leave it out
  // while it holds `defaultValue` (as value() gives it: a choice's name), so those folders keep
  // their keys. Given, not read: a table may be declared on values other than the defaults.
  Param& keyedOnlyWhenChanged(nlohmann::json defaultValue) {
    keyDefault_ = std::move(defaultValue);
    return *this;
  }
  // A text parameter whose values follow a rule rather than a list (--person largest | best | K):
  // `accepts` says whether a value is one, `values` says what they are, for messages and --help.
  Param& acceptedWhen(std::function<bool(const std::string&)> accepts, const std::string& values) {
    accepts_ = std::move(accepts);
    acceptsText_ = values;
    return *this;
  }
  // "" when `v` is acceptable, else why not ("must be >= 1, not 0").
  std::string check(const nlohmann::json& v) const;
  // A value as typed on a command line or after --set KEY=: parsed as this parameter's type
  // (text for Text and Path); a null JSON value when it does not parse as one.
  nlohmann::json parse(const std::string& text) const;
  // check() then set; UsageError "`where` why" when the value is refused ("--set optimize.steps
  // must be >= 1, not 0"). A relative Path is
  // taken relative to `base` when `base` is not empty (a config file's folder).
  void assign(const nlohmann::json& v, const std::string& where, const fs::path& base = {}) const;
  void assignText(const std::string& text, const std::string& where) const;
  // check() of a value as typed: "" or why not, showing the text as typed.
  std::string checkText(const std::string& text) const;
  // What `v` fails to be ("must be >= 1"), without the value; "" when it is acceptable.
  std::string requirement(const nlohmann::json& v) const;

 private:
  friend class ParamTable;
  std::string textRequirement(const std::string& text) const;  // choices_ or accepts_
  std::string key_, name_, help_, flag_;
  Kind kind_ = Kind::Text;
  Range range_;
  std::vector<std::string> choices_;                 // Text: the values allowed (empty: any)
  std::function<bool(const std::string&)> accepts_;  // Text: acceptedWhen()'s rule
  std::string acceptsText_;
  nlohmann::json keyDefault_;  // keyedOnlyWhenChanged(): the default left out of keys
  std::function<nlohmann::json()> get_;
  std::function<void(const nlohmann::json&)> set_;
};

// The parameters of one or more options structs, in declaration order.
class ParamTable {
 public:
  // Parameters added after this call get keys "name.key"; "" = the top level.
  ParamTable& section(const std::string& name);

  Param& add(const std::string& key, int& value, const std::string& help, Range range = {});
  Param& add(const std::string& key, uint64_t& value, const std::string& help, Range range = {});
  Param& add(const std::string& key, double& value, const std::string& help, Range range = {});
  Param& add(const std::string& key, bool& value, const std::string& help);
  Param& add(const std::string& key, fs::path& value, const std::string& help);
  Param& add(const std::string& key, std::string& value, const std::string& help,
             std::vector<std::string> choices = {});
  // A value stored as an enum, named by text.
  template <class E>
  Param& addChoice(const std::string& key, E& value, const std::string& help,
                   std::vector<std::pair<std::string, E>> names);

  const std::deque<Param>& params() const { return params_; }  // a deque: flags keep pointers
  const Param* find(const std::string& key) const;
  // Throws UsageError "`where`: unknown key 'x'".
  const Param& at(const std::string& key, const std::string& where) const;
  void setFlag(const std::string& key, const std::string& flag);
  // Every value against its range: UsageError "KEY must be ..., not ..." for the first refused.
  void validate() const;
  // The values of the keys that start with one of `prefixes`, as a JSON object; keyValues():
  // the same without those keyedOnlyWhenChanged() at their default, for stage keys.
  nlohmann::json values(const std::vector<std::string>& prefixes) const;
  nlohmann::json keyValues(const std::vector<std::string>& prefixes) const;
  // One line per parameter, "  key   type, default v (range): help", for --help and the README.
  std::string reference() const;

 private:
  Param& push(const std::string& key, Param::Kind kind, const std::string& help);
  // The parameter reads and writes `value` (kept by reference: it must outlive the table).
  template <class T>
  static void bindTo(Param& p, T& value) {
    p.get_ = [&value] { return nlohmann::json(value); };
    p.set_ = [&value](const nlohmann::json& j) { value = j.get<T>(); };
  }
  std::string section_;
  std::deque<Param> params_;
};

// validate() of an options struct with a declare(ParamTable&) member: its table, checked.
template <class Options>
void validateOptions(const Options& options) {
  Options copy = options;  // declare() binds to the struct it is called on
  ParamTable table;
  copy.declare(table);
  table.validate();
}

// An options struct's values as a JSON object (its keys as declared), and back: each key of `j`
// assigned and checked as a flag or --set would be (UsageError "`where`: KEY ..." naming it).
template <class Options>
nlohmann::json valuesOf(const Options& options) {
  Options copy = options;
  ParamTable table;
  copy.declare(table);
  return table.values({""});
}
template <class Options>
void assignValues(Options& options, const nlohmann::json& j, const std::string& where) {
  ParamTable table;
  options.declare(table);
  for (const auto& [key, value] : j.items()) table.at(key, where).assign(value, where + ": " + key);
}

template <class E>
Param& ParamTable::addChoice(const std::string& key, E& value, const std::string& help,
                             std::vector<std::pair<std::string, E>> names) {
  Param& p = push(key, Param::Kind::Text, help);
  for (const auto& n : names) p.choices_.push_back(n.first);
  p.get_ = [&value, names] {
    for (const auto& [text, v] : names)
      if (v == value) return nlohmann::json(text);
    return nlohmann::json(names.front().first);
  };
  p.set_ = [&value, names](const nlohmann::json& j) {
    for (const auto& [text, v] : names)
      if (text == j.get<std::string>()) value = v;
  };
  return p;
}

}  // namespace tuv
