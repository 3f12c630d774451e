#include "host/networks/loss_terms.hpp"

#include <algorithm>

#include "host/core/errors.hpp"
#include "host/networks/phase_two.hpp"

namespace tuv {

namespace ol = official_loss;

// Phase 1 (0.training_with_UV.py): L2, gradient and D_s from 1, x0.99 (down to 0.3); D_t and the
// smoothness terms from 0.1, x1.1 (up to 1); the adversarial terms x10.
// Phase 3 (2.trianing_with_UV_img.py): L2, gradient and D_s from 0.8, x0.99 (down to 0.3); D_t
// and the image terms from 0.8, x1.1 (up to 1); the smoothness factor starts at 0 there (so it
// stays 0: no smoothness terms); the UV adversarial terms x30, D_img's x10.
const std::vector<LossTerm>& lossTerms() {
  using L = PhaseOneLosses;
  using I = ImageTerms;
  const double always = NAN;
  const Moves decays = Moves::Decays, grows = Moves::Grows, never = Moves::Never;
  const Term own = Term::Count;
  const double uvGradient = ol::kUvGradient * ol::kUvL2;
  // One term a row, then its columns and its flag's help.
  // clang-format off
  static const std::vector<LossTerm> terms{
      // term                      flag        x   older   official official weight                 moves   start       relative
      {Term::L2,                   "l2",       1,  always, true,  {ol::kUvL2, ol::kUvL2},           decays, {1, 0.8},   own,
       {{"l2", &L::l2}}, "the U, V L2 term"},
      {Term::Gradient,             "gradient", 1,  always, true,  {uvGradient, uvGradient},         decays, {1, 0.8},   own,
       {{"gradient", &L::gradient}}, "the U, V gradient loss"},
      {Term::CrossEntropy,         "ce",       10, 1,      true,  {ol::kCrossEntropy, ol::kCrossEntropy}, never, {1, 1}, own,
       {{"cross_entropy", &L::crossEntropy}},
       "the part cross-entropy; 10 by default, which weighs G's part map up against the U, V terms "
       "(docs/RESULTS.md, \"What the cpu preset learns\")"},
      {Term::CrossEntropyOfChange, "ce_change", 0, 0,      false, {1, 1},                           never,  {1, 1},     own,
       {}, "not in the official: the part cross-entropy counts 1 + this at the pixels where the raw IUV and P^f "
       "disagree on whether they are the person's (skirts, hair, DensePose's spill), where G's own silhouette goes "
       "wrong (0 = off)"},
      // The paper's one L_smo; the official's weights of its three terms are in PhaseOne::tripletTerms.
      {Term::Smoothness,           "smooth",   1,  always, true,  {ol::kUvL2, ol::kUvL2},           grows,  {0.1, 0},   own,
       {{"smooth_spatial", &L::spatialSmoothness, nullptr, "smooth"},
        {"smooth_temporal", &L::temporalSmoothness, nullptr, "smooth"},
        {"smooth_second", &L::secondOrderSmoothness, nullptr, "smooth"}}, "the U, V smoothness terms (v2, v3)"},
      {Term::SpatialGan,           "gan_s",    1,  always, true,  {ol::kGan, ol::kGanPhaseThree},   decays, {1, 0.8},   own,
       {{"gan_s", &L::ganSpatial}}, "G's term of D_s"},
      {Term::TemporalGan,          "gan_t",    1,  always, true,  {ol::kGan, ol::kGanPhaseThree},   grows,  {0.1, 0.8}, own,
       {{"gan_t", &L::ganTemporal}}, "G's term of D_t (v2, v3)"},
      {Term::SpatialDiscriminator, nullptr,    1,  always, true,  {0, 0},                           never,  {1, 1},     own,
       {{"d_s", &L::discSpatial}}, "D_s's own loss"},
      {Term::TemporalDiscriminator, nullptr,   1,  always, true,  {0, 0},                           never,  {1, 1},     own,
       {{"d_t", &L::discTemporal}}, "D_t's own loss"},
      {Term::ImageL2,              "img_l2",   1,  always, true,  {ol::kImageL2, ol::kImageL2},     grows,  {0, 0.8},   own,
       {{"image_l2", nullptr, &I::imageL2}}, "phase 3's image L2 term"},
      {Term::ImageGan,             "gan_img",  1,  always, true,  {ol::kImageGan, ol::kImageGan},   grows,  {0, 0.8},   own,
       {{"gan_img", nullptr, &I::ganImage}}, "phase 3: G's term of D_img"},
      {Term::ImageDiscriminator,   nullptr,    1,  always, true,  {0, 0},                           never,  {1, 1},     own,
       {{"d_img", nullptr, &I::discriminatorLoss}}, "D_img's own loss"},
      {Term::ImageGradientKept,    nullptr,    1,  always, true,  {0, 0},                           never,  {1, 1},     own,
       {{"image_gradient_kept"}}, "of G's image gradients, the share over --image-gradient-floor (the trainer's)"},
      {Term::TemporalL2,           "temporal_l2", 100, 0,  false, {0, 0},                           never,  {1, 1},     Term::L2,
       {{"temporal_l2", &L::temporalL2}},
       "the temporal L2, not in the official: from each frame of a triplet to the next, the change of G's U, V "
       "at each pixel against P^f's, x the L2 term's weight (0 = off); all variants"}};
  // clang-format on
  static const bool inOrder = [] {
    for (size_t i = 0; i < terms.size(); ++i)
      if (terms[i].term != Term(i)) return false;
    return terms.size() == kTerms;
  }();
  if (!inOrder) throw Error("lossTerms: the table is not in Term's order");
  return terms;
}

LossWeights::LossWeights() {
  for (const LossTerm& t : lossTerms()) (*this)[t.term] = t.multiplier;
}

void LossWeights::declare(ParamTable& table) {
  for (const LossTerm& t : lossTerms()) {
    if (!t.flag) continue;
    const std::string help = std::string(t.help) + (t.inOfficial ? " (x the official weight)" : "");
    Param& p = table.add(std::string("lambda_") + t.flag, (*this)[t.term], help, Range::between(0, 1e6));
    if (t.older == t.multiplier) p.keyedOnlyWhenChanged(t.older);
  }
  table
      .addChoice("temporal_l2_of", temporalL2OfResidual,
                 "what the temporal L2 keeps steady: error (G's U, V minus P^f's: G changes as P^f does, P^f's own "
                 "jitter included) or residual (the same and, where the raw IUV covers the pixel, as much again for "
                 "G's U, V minus what its residual is added to, --uv-base: G's change is pulled halfway to that "
                 "base's, steadier than P^f's with --uv-base mean)",
                 std::vector<std::pair<std::string, bool>>{{"error", false}, {"residual", true}})
      .keyedOnlyWhenChanged("error");
  const ScheduleRates official;
  table.add("schedule_every", schedule.every, "steps between the loss schedule's updates (the official 2000)",
            Range::between(1, 10000000));
  // The rates, keyed only when changed (older folders trained at the official's).
  const auto rate = [&](const char* key, double ScheduleRates::*field, const char* help) {
    table.add(key, schedule.*field, help, Range::between(0, 10)).keyedOnlyWhenChanged(official.*field);
  };
  rate("schedule_decay", &ScheduleRates::decay,
       "each update multiplies the L2, gradient and D_s weights by this (the official 0.99; not under "
       "--schedule-floor)");
  rate("schedule_growth", &ScheduleRates::growth,
       "each update multiplies the D_t, smoothness and image weights by this (the official 1.1; not over "
       "--schedule-ceiling)");
  rate("schedule_floor", &ScheduleRates::floor,
       "the decaying weights (L2, gradient, D_s) stop at this factor (the official 0.3)");
  rate("schedule_ceiling", &ScheduleRates::ceiling,
       "the growing weights (D_t, smoothness, image) stop at this factor (the official 1)");
}

std::vector<std::pair<std::string, double>> LossWeights::olderValues() {
  std::vector<std::pair<std::string, double>> values;
  for (const LossTerm& t : lossTerms())
    if (t.flag && !std::isnan(t.older)) values.emplace_back(std::string("lambda_") + t.flag, t.older);
  return values;
}

double scheduleFactor(Term term, int phase, int step, const ScheduleRates& r) {
  const LossTerm& t = lossTerms()[size_t(term)];
  const double start = t.start[phase == 3 ? 1 : 0];
  const int updates = std::max(step, 0) / std::max(r.every, 1);
  switch (t.moves) {
    case Moves::Decays:
      return std::max(r.floor, start * std::pow(r.decay, updates));
    case Moves::Grows:
      return std::min(r.ceiling, start * std::pow(r.growth, updates));
    case Moves::Never:
      break;
  }
  return start;
}

LossSchedule LossSchedule::at(int phase, int step, const LossWeights& weights) {
  LossSchedule s;
  for (const LossTerm& t : lossTerms()) {
    const double multiplier = weights[t.term];
    s[t.term] = t.relativeTo != Term::Count ? s[t.relativeTo] * multiplier  // listed after it
                                            : t.official[phase == 3 ? 1 : 0] *
                                                  (scheduleFactor(t.term, phase, step, weights.schedule) * multiplier);
  }
  s.temporalL2OfResidual = weights.temporalL2OfResidual;
  return s;
}

LossSchedule LossSchedule::official(int phase, int step, const ScheduleRates& rates) {
  LossWeights w;
  for (const LossTerm& t : lossTerms()) w[t.term] = t.inOfficial ? 1 : 0;
  w.temporalL2OfResidual = false;
  w.schedule = rates;
  return at(phase, step, w);
}

const std::vector<LossColumn>& lossColumnTable() {
  static const std::vector<LossColumn> columns = [] {
    std::vector<LossColumn> c;
    for (const LossTerm& t : lossTerms()) c.insert(c.end(), t.columns.begin(), t.columns.end());
    return c;
  }();
  return columns;
}

const std::vector<std::string>& lossColumns() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const LossColumn& c : lossColumnTable()) n.push_back(c.name);
    return n;
  }();
  return names;
}

const std::vector<std::string>& lossProgressTerms() {
  static const std::vector<std::string> terms = [] {
    std::vector<std::string> n;
    for (const LossColumn& c : lossColumnTable()) n.push_back(c.shownAs ? c.shownAs : c.name);
    return n;
  }();
  return terms;
}

size_t columnOf(const std::string& name) {
  const std::vector<std::string>& names = lossColumns();
  const auto at = std::find(names.begin(), names.end(), name);
  if (at == names.end()) throw Error("trainer: no loss column " + name);
  return size_t(at - names.begin());
}

}  // namespace tuv
