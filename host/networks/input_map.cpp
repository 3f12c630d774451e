#include "host/networks/input_map.hpp"

#include <algorithm>
#include <cmath>

#include "host/core/errors.hpp"
#include "host/io/iuv_io.hpp"

namespace tuv {

namespace {
constexpr int kMinPixels = 10;  // per coefficient: fewer, and the part stays as it is

// The terms u^a v^b of the polynomial, in UvInputMap's order.
void termsOf(double u, double v, int degree, double* out) {
  for (int a = 0, k = 0; a <= degree; ++a)
    for (int b = 0; b <= degree - a; ++b) out[k++] = std::pow(u, a) * std::pow(v, b);
}

// One part's normal equations: A^T A (n x n) and A^T [u v] (n x 2), in double.
struct NormalEquations {
  cv::Mat ata, atb;
  size_t pixels = 0;
  explicit NormalEquations(int n) : ata(cv::Mat::zeros(n, n, CV_64F)), atb(cv::Mat::zeros(n, 2, CV_64F)) {}
  void add(const std::vector<double>& t, cv::Vec2f out) {
    const int n = ata.rows;
    double* a = ata.ptr<double>();
    double* b = atb.ptr<double>();
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < n; ++k) a[j * n + k] += t[j] * t[k];
      b[j * 2] += t[j] * out[0];
      b[j * 2 + 1] += t[j] * out[1];
    }
    ++pixels;
  }
};
}  // namespace

UvInputMap UvInputMap::fit(const std::vector<fs::path>& raw, const std::vector<fs::path>& target, int degree) {
  UvInputMap map;
  map.degree = degree;
  map.coefficients.assign(kMaxPart, {});
  if (degree == 0) return map;
  if (raw.size() != target.size()) throw UsageError("input map: one target IUV per raw IUV");
  const int n = terms(degree);
  std::vector<NormalEquations> parts;
  for (int p = 0; p < kMaxPart; ++p) parts.emplace_back(n);  // each its own matrices (copies would share them)
  std::vector<double> t(n);
  for (size_t i = 0; i < raw.size(); ++i) {
    const UvMap r = readIuv(raw[i]), g = readIuv(target[i]);
    if (r.size() != g.size()) throw InputError(target[i].string(), "is not the size of the raw IUV");
    for (int y = 0; y < r.height(); ++y)
      for (int x = 0; x < r.width(); ++x) {
        const int part = r.part.at<uint8_t>(y, x);
        if (part == 0 || part > kMaxPart || part != g.part.at<uint8_t>(y, x)) continue;
        const cv::Vec2f in = r.uv.at<cv::Vec2f>(y, x);
        termsOf(in[0], in[1], degree, t.data());
        parts[part - 1].add(t, g.uv.at<cv::Vec2f>(y, x));
      }
  }
  for (int p = 0; p < kMaxPart; ++p) {
    if (parts[p].pixels < size_t(kMinPixels) * n) continue;
    cv::Mat x;
    cv::solve(parts[p].ata, parts[p].atb, x, cv::DECOMP_SVD);  // least squares, defined if ill-conditioned
    std::vector<double>& c = map.coefficients[p];
    for (int k = 0; k < n; ++k) c.push_back(x.at<double>(k, 0));
    for (int k = 0; k < n; ++k) c.push_back(x.at<double>(k, 1));
  }
  return map;
}

cv::Vec2f UvInputMap::at(int part, cv::Vec2f uv) const {
  if (identity() || part < 1 || part > kMaxPart || coefficients[part - 1].empty()) return uv;
  const int n = terms(degree);
  double t[terms(kMaxDegree)];
  termsOf(uv[0], uv[1], degree, t);
  const std::vector<double>& c = coefficients[part - 1];
  double u = 0, v = 0;
  for (int k = 0; k < n; ++k) {
    u += c[k] * t[k];
    v += c[n + k] * t[k];
  }
  return {float(std::clamp(u, 0.0, 1.0)), float(std::clamp(v, 0.0, 1.0))};
}

UvMap UvInputMap::apply(const UvMap& raw) const {
  if (identity()) return raw;
  UvMap m = raw.clone();
  for (int y = 0; y < m.height(); ++y)
    for (int x = 0; x < m.width(); ++x) {
      const int part = m.part.at<uint8_t>(y, x);
      if (part != 0) m.uv.at<cv::Vec2f>(y, x) = at(part, m.uv.at<cv::Vec2f>(y, x));
    }
  return m;
}

nlohmann::json UvInputMap::toJson() const { return {{"degree", degree}, {"coefficients", coefficients}}; }

UvInputMap UvInputMap::fromJson(const nlohmann::json& j, const std::string& where) {
  auto bad = [&](const std::string& why) { return InputError(where, "input_map: " + why); };
  if (!j.is_object() || !j.contains("degree") || !j["degree"].is_number_integer())
    throw bad("an object with an integer degree expected");
  UvInputMap map;
  map.degree = j["degree"].get<int>();
  if (map.degree < 0 || map.degree > kMaxDegree)
    throw bad("degree " + std::to_string(map.degree) + ", not 0.." + std::to_string(kMaxDegree));
  const nlohmann::json& c = j.value("coefficients", nlohmann::json());
  if (!c.is_array() || c.size() != size_t(kMaxPart))
    throw bad("coefficients: " + std::to_string(kMaxPart) + " lists expected (one per part)");
  const size_t n = 2 * size_t(terms(map.degree));
  for (size_t p = 0; p < c.size(); ++p) {
    if (!c[p].is_array() || (!c[p].empty() && c[p].size() != n))
      throw bad("part " + std::to_string(p + 1) + ": none or " + std::to_string(n) + " coefficients expected");
    std::vector<double> values;
    for (const nlohmann::json& v : c[p]) {
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        throw bad("part " + std::to_string(p + 1) + ": a coefficient is not a finite number");
      values.push_back(v.get<double>());
    }
    map.coefficients.push_back(std::move(values));
  }
  return map;
}

}  // namespace tuv
