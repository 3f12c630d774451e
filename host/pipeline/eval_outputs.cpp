// eval.md, eval.json and eval.csv from one table of a variant's metrics (evalMarkdown,
// writeEvalOutputs: host/pipeline/eval_job.hpp).
#include <cstdio>
#include <functional>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "host/core/files.hpp"
#include "host/pipeline/eval_job.hpp"

namespace tuv {

namespace {
std::string fmt(double v, const char* f) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
}  // namespace

namespace {
// A variant's metrics, in the order of eval.json's and eval.csv's columns (after the variant and
// its frames): the key, the value (none where the variant has no such measure: null, an empty
// field, "-"), and eval.md's heading and format where the table for people shows it.
struct MetricColumn {
  const char* key;
  std::function<std::optional<double>(const VariantMetrics&)> value;
  bool mayBeMissing;         // eval.csv: std::to_string, else the stream's 6 digits
  const char* heading = "";  // eval.md; "" = not shown there
  const char* format = "";
  double shownScale = 1;         // eval.md shows value x this
  bool needsLpipsModel = false;  // eval.md: "unavailable" without --lpips
};

const std::vector<MetricColumn>& metricColumns() {
  using M = VariantMetrics;
  auto drift = [](double DriftStats::*field) {
    return [field](const M& m) { return m.drift ? std::optional<double>((*m.drift).*field) : std::nullopt; };
  };
  static const std::vector<MetricColumn> columns{
      {"coverage", [](const M& m) { return m.coverage; }, true, "coverage", "%.1f %%", 100},
      {"psnr_fg", [](const M& m) { return m.psnrForeground; }, false, "PSNR fg (dB)", "%.2f"},
      {"psnr", [](const M& m) { return m.psnr; }, false, "PSNR (dB)", "%.2f"},
      {"ssim", [](const M& m) { return m.ssim; }, false, "SSIM", "%.4f"},
      {"lpips", [](const M& m) { return m.lpips; }, true, "LPIPS", "%.4f", 1, true},
      {"tof", [](const M& m) { return m.tof; }, false, "tOF (px)", "%.4f"},
      {"tlp", [](const M& m) { return m.tlp; }, true, "tLP", "%.4f", 1, true},
      {"tdiff", [](const M& m) { return m.tdiff; }, true, "T-diff", "%.3f"},
      {"drift_mean", drift(&DriftStats::mean), true, "drift (texels)", "%.3f"},
      {"drift_p95", drift(&DriftStats::p95), true},
      {"drift_part_changes",
       [](const M& m) { return m.drift ? std::optional<double>(m.drift->partChangeShare()) : std::nullopt; }, true},
      {"seconds", [](const M& m) { return m.seconds; }, false}};
  return columns;
}
}  // namespace

std::string evalMarkdown(const EvalReport& r) {
  std::ostringstream s, rule;
  s << "| variant |";
  rule << "|---|";
  for (const MetricColumn& c : metricColumns())
    if (*c.heading) s << ' ' << c.heading << " |", rule << "---|";
  s << '\n' << rule.str() << '\n';
  for (const auto& m : r.rows) {
    s << "| " << m.name << " |";
    for (const MetricColumn& c : metricColumns()) {
      if (!*c.heading) continue;
      const std::optional<double> v = c.value(m);
      s << ' '
        << (v                                        ? fmt(c.shownScale * *v, c.format)
            : c.needsLpipsModel && !r.lpipsAvailable ? "unavailable"
                                                     : "-")
        << " |";
    }
    s << '\n';
  }
  return s.str();
}

void writeEvalOutputs(const fs::path& out, const EvalReport& r) {
  writeFileAtomic(
      out / "eval.md",
      evalMarkdown(r) +
          "\nPSNR: mean over frames, an exact frame counted as 100 dB. T-diff: mean per "
          "foreground pixel (whose texel both frames saw) of the L1 (B+G+R, 0..255) "
          "difference between a frame and its neighbour warped by the motion the UV maps "
          "give. drift: texel drift against the true flow, in texels of a --tile tile "
          "(tuv synth only; a pixel whose part changed counts a tenth of a tile, and "
          "eval.json's drift_part_changes is their share). UV variants show the input frame outside the mask.\n" +
          (r.lpipsAvailable ? "" : "LPIPS, tLP: no LPIPS model given (--lpips model.onnx).\n"));
  nlohmann::json rows = nlohmann::json::array();
  std::ostringstream csv;
  csv << "variant,frames";
  for (const MetricColumn& c : metricColumns()) csv << ',' << c.key;
  csv << '\n';
  for (const auto& m : r.rows) {
    nlohmann::json row{{"variant", m.name}, {"frames", m.frames}};
    csv << m.name << ',' << m.frames;
    for (const MetricColumn& c : metricColumns()) {
      const std::optional<double> v = c.value(m);
      row[c.key] = v ? nlohmann::json(*v) : nlohmann::json(nullptr);
      csv << ',';
      if (c.mayBeMissing)
        csv << (v ? std::to_string(*v) : std::string());
      else
        csv << *v;
    }
    csv << '\n';
    rows.push_back(row);
  }
  writeFileAtomic(
      out / "eval.json",
      nlohmann::json{{"command", "eval"}, {"lpips_available", r.lpipsAvailable}, {"variants", rows}}.dump(2) + "\n");
  writeFileAtomic(out / "eval.csv", csv.str());
}

}  // namespace tuv
