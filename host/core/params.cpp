#include "host/core/params.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
std::string number(double v) {
  std::ostringstream s;
  s << std::setprecision(12) << v;
  return s.str();
}

// How a refused value is shown: as typed for text, as JSON otherwise ("nan", not "null").
std::string shown(const nlohmann::json& v) {
  if (v.is_string()) return "'" + v.get<std::string>() + "'";
  if (v.is_number_float()) return number(v.get<double>());
  return v.dump();
}

// The whole of `text` as a number; false if anything is left over or nothing was read.
bool parseNumber(const std::string& text, double& out) {
  if (text.empty() || std::isspace(static_cast<unsigned char>(text[0]))) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(text.c_str(), &end);
  return end && *end == '\0';
}
// The whole of `text` as a decimal integer; one too large for 64 bits comes back clamped (the
// range then refuses it).
bool parseInteger(const std::string& text, long long& out) {
  if (text.empty() || std::isspace(static_cast<unsigned char>(text[0]))) return false;
  char* end = nullptr;
  out = std::strtoll(text.c_str(), &end, 10);
  return end && *end == '\0';
}
bool parseUnsigned(const std::string& text, unsigned long long& out) {
  if (text.empty() || !std::isdigit(static_cast<unsigned char>(text[0]))) return false;
  char* end = nullptr;
  out = std::strtoull(text.c_str(), &end, 10);
  return end && *end == '\0';
}
}  // namespace

bool Range::contains(double v) const { return std::isfinite(v) && (minExcluded ? v > min : v >= min) && v <= max; }

std::string Range::describe() const {
  const bool low = std::isfinite(min), high = std::isfinite(max);
  if (low && high)
    return minExcluded ? "> " + number(min) + " and <= " + number(max) : number(min) + ".." + number(max);
  if (low) return (minExcluded ? "> " : ">= ") + number(min);
  if (high) return "<= " + number(max);
  return "";
}

std::string Param::flag() const {
  if (!flag_.empty()) return flag_;
  std::string f = name_;
  for (char& c : f)
    if (c == '_') c = '-';
  return (defaultsOn() ? "--no-" : "--") + f;
}

std::string Param::typeName() const {
  switch (kind_) {
    case Kind::Integer:
      return "an integer";
    case Kind::Unsigned:
      return "a non-negative integer";
    case Kind::Number:
      return "a number";
    case Kind::Boolean:
      return "true or false";
    case Kind::Path:
      return "a path (string)";
    default:
      return "a string";
  }
}

std::string Param::valuesText() const {
  if (accepts_) return acceptsText_;
  if (!choices_.empty()) {
    std::string s;
    for (const auto& c : choices_) s += (s.empty() ? "" : " | ") + c;
    return s;
  }
  return kind_ == Kind::Integer || kind_ == Kind::Unsigned || kind_ == Kind::Number ? range_.describe() : "";
}

namespace {
// Whether `v` is a value of `kind` at all (range and choices aside).
bool hasKind(Param::Kind kind, const nlohmann::json& v) {
  switch (kind) {
    case Param::Kind::Integer:
      return v.is_number_integer();
    case Param::Kind::Unsigned:
      return v.is_number_unsigned();
    case Param::Kind::Number:
      return v.is_number();
    case Param::Kind::Boolean:
      return v.is_boolean();
    case Param::Kind::Text:
    case Param::Kind::Path:
      return v.is_string();
  }
  return false;
}
}  // namespace

std::string Param::requirement(const nlohmann::json& v) const {
  if (!hasKind(kind_, v)) return "must be " + typeName();
  const bool fitsInt = kind_ != Kind::Integer || (v.get<double>() >= std::numeric_limits<int>::min() &&
                                                  v.get<double>() <= std::numeric_limits<int>::max());
  if (v.is_number() && (!range_.contains(v.get<double>()) || !fitsInt)) {
    const std::string r = range_.describe();
    return "must be " + (r.empty() ? "a finite number" : r);
  }
  return v.is_string() ? textRequirement(v.get<std::string>()) : "";
}

std::string Param::textRequirement(const std::string& text) const {
  if (!choices_.empty() && std::find(choices_.begin(), choices_.end(), text) == choices_.end()) {
    std::string list;
    for (size_t i = 0; i < choices_.size(); ++i)
      list += (i == 0 ? "" : i + 1 == choices_.size() ? " or " : ", ") + choices_[i];
    return "must be " + list;
  }
  if (accepts_ && !accepts_(text)) return "must be " + acceptsText_;
  return "";
}

std::string Param::check(const nlohmann::json& v) const {
  const std::string need = requirement(v);
  return need.empty() ? "" : need + ", not " + shown(v);
}

nlohmann::json Param::parse(const std::string& text) const {
  double d = 0;
  long long i = 0;
  unsigned long long u = 0;
  switch (kind_) {
    case Kind::Integer:
      if (parseInteger(text, i)) return i;
      return parseNumber(text, d) ? nlohmann::json(d) : nlohmann::json();  // refused as "not an integer"
    case Kind::Unsigned:
      if (parseUnsigned(text, u)) return static_cast<uint64_t>(u);
      if (parseInteger(text, i)) return i;  // negative: refused as "not a non-negative integer"
      return parseNumber(text, d) ? nlohmann::json(d) : nlohmann::json();
    case Kind::Number:
      return parseNumber(text, d) ? nlohmann::json(d) : nlohmann::json();
    case Kind::Boolean:  // as in JSON
      if (text == "true") return true;
      if (text == "false") return false;
      return nlohmann::json();
    default:
      return text;
  }
}

void Param::assign(const nlohmann::json& v, const std::string& where, const fs::path& base) const {
  const std::string why = check(v);
  if (!why.empty()) throw UsageError(where + " " + why);
  if (kind_ == Kind::Path && !base.empty()) {
    const fs::path p = v.get<std::string>();
    set_(p.empty() || p.is_absolute() ? p.string() : (base / p).string());
    return;
  }
  set_(v);
}

void Param::assignText(const std::string& text, const std::string& where) const {
  const std::string why = checkText(text);
  if (!why.empty()) throw UsageError(where + " " + why);
  assign(parse(text), where);
}

std::string Param::checkText(const std::string& text) const {
  const nlohmann::json v = parse(text);
  const std::string need = v.is_null() ? "must be " + typeName() : requirement(v);
  return need.empty() ? "" : need + ", not '" + text + "'";  // as typed, not as read
}

ParamTable& ParamTable::section(const std::string& name) {
  section_ = name;
  return *this;
}

Param& ParamTable::push(const std::string& key, Param::Kind kind, const std::string& help) {
  Param& p = params_.emplace_back();
  p.name_ = key;
  p.key_ = section_.empty() ? key : section_ + "." + key;
  p.kind_ = kind;
  p.help_ = help;
  return p;
}

Param& ParamTable::add(const std::string& key, int& value, const std::string& help, Range range) {
  Param& p = push(key, Param::Kind::Integer, help);
  p.range_ = range;
  bindTo(p, value);
  return p;
}

Param& ParamTable::add(const std::string& key, uint64_t& value, const std::string& help, Range range) {
  Param& p = push(key, Param::Kind::Unsigned, help);
  p.range_ = range;  // below 0 is refused as not of the type
  bindTo(p, value);
  return p;
}

Param& ParamTable::add(const std::string& key, double& value, const std::string& help, Range range) {
  Param& p = push(key, Param::Kind::Number, help);
  p.range_ = range;
  bindTo(p, value);
  return p;
}

Param& ParamTable::add(const std::string& key, bool& value, const std::string& help) {
  Param& p = push(key, Param::Kind::Boolean, help);
  bindTo(p, value);
  return p;
}

Param& ParamTable::add(const std::string& key, fs::path& value, const std::string& help) {
  Param& p = push(key, Param::Kind::Path, help);
  p.get_ = [&value] { return nlohmann::json(value.string()); };
  p.set_ = [&value](const nlohmann::json& j) { value = j.get<std::string>(); };
  return p;
}

Param& ParamTable::add(const std::string& key, std::string& value, const std::string& help,
                       std::vector<std::string> choices) {
  Param& p = push(key, Param::Kind::Text, help);
  p.choices_ = std::move(choices);
  bindTo(p, value);
  return p;
}

const Param* ParamTable::find(const std::string& key) const {
  for (const Param& p : params_)
    if (p.key() == key) return &p;
  return nullptr;
}

const Param& ParamTable::at(const std::string& key, const std::string& where) const {
  const Param* p = find(key);
  if (!p) throw UsageError(where + ": unknown key '" + key + "'");
  return *p;
}

void ParamTable::setFlag(const std::string& key, const std::string& flag) {
  for (Param& p : params_)
    if (p.key() == key) p.flag_ = flag;
}

void ParamTable::validate() const {
  for (const Param& p : params_) {
    const std::string why = p.check(p.value());
    if (!why.empty()) throw UsageError(p.key() + " " + why);
  }
}

nlohmann::json ParamTable::values(const std::vector<std::string>& prefixes) const {
  nlohmann::json out = nlohmann::json::object();
  for (const Param& p : params_)
    for (const auto& prefix : prefixes)
      if (p.key().rfind(prefix, 0) == 0) out[p.key()] = p.value();
  return out;
}

nlohmann::json ParamTable::keyValues(const std::vector<std::string>& prefixes) const {
  nlohmann::json out = values(prefixes);
  for (const Param& p : params_)
    if (!p.keyDefault_.is_null() && out.contains(p.key()) && p.value() == p.keyDefault_) out.erase(p.key());
  return out;
}

std::string ParamTable::reference() const {
  std::ostringstream s;
  for (const Param& p : params_) {
    const std::string& k = p.key();
    const std::string values = p.valuesText();
    s << "  " << k << std::string(k.size() < 28 ? 28 - k.size() : 1, ' ') << p.typeName() << ", default "
      << p.value().dump() << (values.empty() ? "" : " (" + values + ")") << ": " << p.help() << "\n";
  }
  return s.str();
}

}  // namespace tuv
