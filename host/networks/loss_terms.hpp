#pragma once
// G's loss terms by name, one entry each (lossTerms()): the official weight, how the official
// schedule moves it, its multiplier flag (--lambda-*), the value older model folders were trained
// with, and the loss.csv columns it is logged in. A step's weights (LossSchedule), the
// multipliers and their flags (LossWeights), loss.csv's columns, the progress line and loss.png
// all derive from it. A new term is one entry here, its Term, and the code that computes it with
// schedule[Term::X] (docs/ARCHITECTURE.md, "Adding a loss term").
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "host/core/params.hpp"

namespace tuv {

class Tensor;
struct PhaseOneLosses;
class ImageTerms;

// In lossTerms()'s order, which is loss.csv's.
enum class Term {
  L2,                     // G's U, V against P^f's on the first frame of each triplet
  Gradient,               // their image gradients
  CrossEntropy,           // G's part map against P^f's
  CrossEntropyOfChange,   // not in the official: the cross-entropy's extra weight where raw and P^f disagree
  Smoothness,             // the paper's one L_smo, three terms (v2, v3)
  SpatialGan,             // G's term of D_s
  TemporalGan,            // G's term of D_t (v2, v3)
  SpatialDiscriminator,   // D_s's own loss (real + fake)
  TemporalDiscriminator,  // D_t's own loss
  ImageL2,                // phase 3: the rendered frames against the real ones
  ImageGan,               // phase 3: G's term of D_img
  ImageDiscriminator,     // D_img's own loss
  ImageGradientKept,      // phase 3: the share of G's image gradients over the floor (no loss)
  TemporalL2,             // not in the official: the change of G's U, V from frame to frame against P^f's
  Count
};
constexpr size_t kTerms = size_t(Term::Count);

// How the official schedule moves the weights every `every` steps of a phase
// (0.training_with_UV.py and 2.trianing_with_UV_img.py: decay_step and the factors).
struct ScheduleRates {
  int every = 2000;     // steps between updates
  double decay = 0.99;  // the decaying factors' per update
  double growth = 1.1;  // the growing factors' per update
  double floor = 0.3;   // the decaying factors stop here
  double ceiling = 1;   // the growing factors stop here
};
enum class Moves { Decays, Grows, Never };

// One loss.csv column: where its value is read (a phase-one loss, an image term, or neither: the
// trainer's own), and the progress line's term it is shown in (columns of one term are summed).
struct LossColumn {
  const char* name;
  Tensor PhaseOneLosses::*phaseOne = nullptr;
  const Tensor& (ImageTerms::*image)() const = nullptr;
  const char* shownAs = nullptr;  // nullptr: its name
};

struct LossTerm {
  Term term;
  const char* flag;   // the multiplier: --lambda-<flag>, lambda_<flag> in options.json; nullptr: none
  double multiplier;  // its default (1 = the official weight)
  // Model folders written before this term or its default were trained with this multiplier
  // (NaN: it was always there). Equal to the default: the flag is keyed only when changed.
  double older;
  bool inOfficial;     // false: not in the official code (LossSchedule::official leaves it at 0)
  double official[2];  // the official weight in phases 1 and 3
  Moves moves;
  double start[2];  // the schedule's factor at the start of phases 1 and 3 (0: not in that phase)
  Term relativeTo;  // its weight is that term's times the multiplier (Count: its own)
  std::vector<LossColumn> columns;
  const char* help;  // of its flag
};
const std::vector<LossTerm>& lossTerms();  // in Term's order

// Every term's multiplier (1 = the official weight), the temporal L2's one option that is not
// a weight, and the schedule's rates: the flags of tuv train.
struct LossWeights {
  LossWeights();
  std::array<double, kTerms> multiplier;
  bool temporalL2OfResidual = true;  // LossSchedule::temporalL2OfResidual (--temporal-l2-of; models before it: false)
  ScheduleRates schedule;
  double& operator[](Term t) { return multiplier[size_t(t)]; }
  double operator[](Term t) const { return multiplier[size_t(t)]; }
  void declare(ParamTable& table);
  // options.json's values of the flags as model folders from before them were trained.
  static std::vector<std::pair<std::string, double>> olderValues();
};

// The official schedule's factor of `term` at step `step` (from 1) of phase `phase` (1 or 3).
double scheduleFactor(Term term, int phase, int step, const ScheduleRates& rates = {});

// One step's weights: each term's official weight x its schedule factor x its multiplier.
struct LossSchedule {
  std::array<double, kTerms> weight{};
  bool temporalL2OfResidual = false;  // where the raw IUV covers: G's U, V minus its base (Generator::uvBase)
  double& operator[](Term t) { return weight[size_t(t)]; }
  double operator[](Term t) const { return weight[size_t(t)]; }
  // At step `step` (from 1) of phase `phase` (1 or 3), with these multipliers and rates.
  static LossSchedule at(int phase, int step, const LossWeights& weights);
  // The official code's: every multiplier 1, the terms it does not have at 0.
  static LossSchedule official(int phase, int step, const ScheduleRates& rates = {});
};

// loss.csv's columns in order, each's progress term, and a column's index (Error for a name
// that is no column).
const std::vector<LossColumn>& lossColumnTable();
const std::vector<std::string>& lossColumns();
const std::vector<std::string>& lossProgressTerms();
size_t columnOf(const std::string& name);

}  // namespace tuv
