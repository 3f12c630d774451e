#pragma once
// Adam for the network engine: the paper's beta1 0.5, gradient-norm clipping over all
// parameters together, every step on the device (kernels/nn_adam.cl) with nothing copied to the
// host. The global norm is summed in a fixed order, so a step gives the same bits every run.
#include <vector>

#include "host/core/params.hpp"
#include "host/nn/tensor.hpp"

namespace tuv {

struct AdamOptions {
  double rate = 1e-5;  // the paper's phase 1 (phase 3: 1e-6)
  double beta1 = 0.5;  // the paper's; Adam's default is 0.9
  double beta2 = 0.999;
  double epsilon = 1e-8;
  double clipNorm = 0;  // the gradients' global L2 norm is scaled down to this; 0 = off
  // Its parameters; without the rate for a user that declares its own (the trainer's presets).
  void declare(ParamTable& table, bool withRate = true);
};

class Adam {
 public:
  // The parameters it updates, in a fixed order; moments start at zero.
  Adam(TensorPool& pool, const AdamOptions& options, const std::vector<Tensor*>& parameters);
  // One step: each parameter from its gradient (same order, same shapes).
  void step(const std::vector<Tensor*>& gradients);
  void setRate(double rate) { options_.rate = rate; }  // from the next step on (a rate schedule)
  int steps() const { return steps_; }
  // The gradients' global norm before clipping at the last step (downloads two floats: for
  // progress lines, not needed by step()).
  double lastGradientNorm();

  // The optimizer's state in a checkpoint: "<prefix>m.<i>", "<prefix>v.<i>" for parameter i and
  // the step count in the metadata ("<prefix>steps"), so that save -> load -> continue gives the
  // same bits as never stopping. load() refuses a checkpoint whose state does not fit these
  // parameters (InputError naming `file`).
  void save(Checkpoint& checkpoint, const std::string& prefix = "adam.");
  void load(const Checkpoint& checkpoint, const fs::path& file, const std::string& prefix = "adam.");
  // The names and shapes save() writes, for checkCheckpointShapes.
  std::map<std::string, std::vector<int64_t>> stateShapes(const std::string& prefix = "adam.") const;

 private:
  TensorPool& pool_;
  AdamOptions options_;
  std::vector<Tensor*> parameters_;
  std::vector<Tensor> m_, v_;
  Tensor partial_, scale_;
  std::vector<size_t> chunkOffset_;  // where each gradient's chunks start in partial_
  cl::Kernel sumSquares_, clipScale_, update_;
  int steps_ = 0;
};

// The C++ reference of step t (from 1) in double, for the tests: w, m, v updated in place.
void adamReference(std::vector<HostTensor>& w, const std::vector<HostTensor>& g, std::vector<HostTensor>& m,
                   std::vector<HostTensor>& v, int t, const AdamOptions& options, double* gradientNorm = nullptr);

}  // namespace tuv
