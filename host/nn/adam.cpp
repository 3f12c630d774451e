#include "host/nn/adam.hpp"

#include <cmath>

#include "host/core/errors.hpp"

namespace tuv {

namespace {
constexpr int kNormChunk = 256;  // gradient values per work-item of nn_sum_squares; NORM_CHUNK
constexpr size_t kLocal = 64;

std::string stateName(const std::string& prefix, const char* which, size_t i) {
  return prefix + which + std::to_string(i);
}

std::string adamBuildOptions() { return buildOptions({{"NORM_CHUNK", kNormChunk}}); }
size_t chunksOf(size_t n) { return (n + kNormChunk - 1) / kNormChunk; }
}  // namespace

void AdamOptions::declare(ParamTable& t, bool withRate) {
  if (withRate) t.add("rate", rate, "Adam's learning rate", {0, 1, true});
  t.add("beta1", beta1, "Adam's first-moment decay (the paper's 0.5)", Range::between(0, 0.999999));
  t.add("beta2", beta2, "Adam's second-moment decay", Range::between(0, 0.999999));
  t.add("epsilon", epsilon, "Adam's epsilon", {0, 1, true});
  t.add("clip_norm", clipNorm, "scale the gradients down to this global L2 norm (0 = off)", Range::between(0, 1e9));
}

Adam::Adam(TensorPool& pool, const AdamOptions& options, const std::vector<Tensor*>& parameters)
    : pool_(pool), options_(options), parameters_(parameters) {
  size_t chunks = 0;
  for (Tensor* p : parameters_) {
    m_.emplace_back(pool, p->shape());
    v_.emplace_back(pool, p->shape());
    m_.back().upload(std::vector<float>(p->count(), 0.0f));
    v_.back().upload(std::vector<float>(p->count(), 0.0f));
    chunkOffset_.push_back(chunks);
    chunks += chunksOf(p->count());
  }
  partial_ = Tensor(pool, {static_cast<int64_t>(std::max<size_t>(chunks, 1))});
  scale_ = Tensor(pool, {2});
  Device& d = pool.device();
  sumSquares_ = d.kernel("nn_adam.cl", "nn_sum_squares", adamBuildOptions());
  clipScale_ = d.kernel("nn_adam.cl", "nn_clip_scale", adamBuildOptions());
  update_ = d.kernel("nn_adam.cl", "nn_adam", adamBuildOptions());
}

void Adam::step(const std::vector<Tensor*>& gradients) {
  if (gradients.size() != parameters_.size()) throw Error("adam: one gradient per parameter expected");
  for (size_t i = 0; i < gradients.size(); ++i)
    if (gradients[i]->shape() != parameters_[i]->shape()) throw Error("adam: a gradient of another shape");
  ++steps_;
  cl::CommandQueue& q = pool_.device().queue();
  size_t chunks = 0;
  for (size_t i = 0; i < gradients.size(); ++i) {
    const int n = static_cast<int>(gradients[i]->count());
    if (n == 0) continue;
    setArgs(sumSquares_, gradients[i]->buffer(), n, partial_.buffer(), static_cast<int>(chunkOffset_[i]));
    launch(q, sumSquares_, chunksOf(n), kLocal);
    chunks = chunkOffset_[i] + chunksOf(n);
  }
  setArgs(clipScale_, partial_.buffer(), static_cast<int>(chunks), static_cast<float>(options_.clipNorm),
          scale_.buffer());
  launch(q, clipScale_, 1, 1);
  const double b1 = options_.beta1, b2 = options_.beta2;
  for (size_t i = 0; i < parameters_.size(); ++i) {
    const int n = static_cast<int>(parameters_[i]->count());
    if (n == 0) continue;
    setArgs(update_, parameters_[i]->buffer(), gradients[i]->buffer(), m_[i].buffer(), v_[i].buffer(), scale_.buffer(),
            static_cast<float>(options_.rate), static_cast<float>(b1), static_cast<float>(b2),
            static_cast<float>(1 - std::pow(b1, steps_)), static_cast<float>(1 - std::pow(b2, steps_)),
            static_cast<float>(options_.epsilon), n);
    launch(q, update_, n, kLocal);
  }
}

double Adam::lastGradientNorm() { return scale_.download()[1]; }

void Adam::save(Checkpoint& c, const std::string& prefix) {
  for (size_t i = 0; i < parameters_.size(); ++i) {
    c.tensors[stateName(prefix, "m.", i)] = m_[i].toHost();
    c.tensors[stateName(prefix, "v.", i)] = v_[i].toHost();
  }
  c.metadata[prefix + "steps"] = std::to_string(steps_);
}

void Adam::load(const Checkpoint& c, const fs::path& file, const std::string& prefix) {
  const auto steps = c.metadata.find(prefix + "steps");
  if (steps == c.metadata.end()) throw InputError(file.string(), "holds no optimizer state (" + prefix + "steps)");
  int n = 0;
  try {
    n = std::stoi(steps->second);
  } catch (const std::exception&) {
    n = -1;
  }
  if (n < 0) throw InputError(file.string(), prefix + "steps is not a step count: '" + steps->second + "'");
  std::vector<const HostTensor*> state;
  for (size_t i = 0; i < parameters_.size(); ++i)
    for (const char* which : {"m.", "v."}) {
      const std::string name = stateName(prefix, which, i);
      const auto it = c.tensors.find(name);
      if (it == c.tensors.end() || it->second.shape != parameters_[i]->shape())
        throw InputError(file.string(), "optimizer state '" + name + "' is missing or of another shape");
      state.push_back(&it->second);
    }
  for (size_t i = 0; i < parameters_.size(); ++i) {
    m_[i].upload(state[2 * i]->data);
    v_[i].upload(state[2 * i + 1]->data);
  }
  steps_ = n;
}

std::map<std::string, std::vector<int64_t>> Adam::stateShapes(const std::string& prefix) const {
  std::map<std::string, std::vector<int64_t>> shapes;
  for (size_t i = 0; i < parameters_.size(); ++i)
    for (const char* which : {"m.", "v."}) shapes[stateName(prefix, which, i)] = parameters_[i]->shape();
  return shapes;
}

void adamReference(std::vector<HostTensor>& w, const std::vector<HostTensor>& g, std::vector<HostTensor>& m,
                   std::vector<HostTensor>& v, int t, const AdamOptions& o, double* gradientNorm) {
  double sum = 0;
  for (const HostTensor& gi : g)
    for (float x : gi.data) sum += double(x) * x;
  const double norm = std::sqrt(sum);
  const double scale = o.clipNorm > 0 && norm > o.clipNorm ? o.clipNorm / norm : 1.0;
  if (gradientNorm) *gradientNorm = norm;
  // The constants as the device takes them (float): 0.999 as a float is 1.3e-5 away from 0.999,
  // which would otherwise show in every step.
  const double b1 = static_cast<float>(o.beta1), b2 = static_cast<float>(o.beta2);
  const double rate = static_cast<float>(o.rate), eps = static_cast<float>(o.epsilon);
  const double c1 = static_cast<float>(1 - std::pow(o.beta1, t)), c2 = static_cast<float>(1 - std::pow(o.beta2, t));
  for (size_t i = 0; i < w.size(); ++i)
    for (size_t k = 0; k < w[i].data.size(); ++k) {
      const double gk = g[i].data[k] * scale;
      const double mk = b1 * m[i].data[k] + (1 - b1) * gk;
      const double vk = b2 * v[i].data[k] + (1 - b2) * gk * gk;
      m[i].data[k] = static_cast<float>(mk);
      v[i].data[k] = static_cast<float>(vk);
      w[i].data[k] = static_cast<float>(w[i].data[k] - rate * (mk / c1) / (std::sqrt(vk / c2) + eps));
    }
}

}  // namespace tuv
