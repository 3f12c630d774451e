#pragma once
// What training needs of a network: its parameters by name and their gradients, in
// one fixed order, and their checkpoint tensors. A network (the generator, a discriminator, a
// test's small net) owns its layers and implements these two lists.
#include <string>
#include <utility>
#include <vector>

#include "host/nn/checkpoint.hpp"
#include "host/nn/tensor.hpp"

namespace tuv {

class Model {
 public:
  virtual ~Model() = default;
  // Parameters by name ("conv1.weight", ...), in a fixed order.
  virtual std::vector<std::pair<std::string, Tensor*>> namedParameters() = 0;
  // Their gradients, in the same order and shapes.
  virtual std::vector<Tensor*> gradients() = 0;
  std::vector<Tensor*> parameters();
};

// The weights as checkpoint tensors "<prefix><name>".
void saveWeights(Model& model, Checkpoint& checkpoint, const std::string& prefix = "");
// Loads them back; InputError naming `file` when one is missing or of another shape.
void loadWeights(Model& model, const Checkpoint& checkpoint, const fs::path& file, const std::string& prefix = "");
// Names and shapes of the weights, for checkCheckpointShapes.
std::map<std::string, std::vector<int64_t>> weightShapes(Model& model, const std::string& prefix = "");

}  // namespace tuv
