#include "host/nn/model.hpp"

#include "host/core/errors.hpp"

namespace tuv {

std::vector<Tensor*> Model::parameters() {
  std::vector<Tensor*> p;
  for (const auto& [name, tensor] : namedParameters()) p.push_back(tensor);
  return p;
}

void saveWeights(Model& model, Checkpoint& checkpoint, const std::string& prefix) {
  for (const auto& [name, tensor] : model.namedParameters()) checkpoint.tensors[prefix + name] = tensor->toHost();
}

void loadWeights(Model& model, const Checkpoint& checkpoint, const fs::path& file, const std::string& prefix) {
  std::vector<std::pair<Tensor*, const HostTensor*>> found;
  for (const auto& [name, tensor] : model.namedParameters()) {
    const auto it = checkpoint.tensors.find(prefix + name);
    if (it == checkpoint.tensors.end() || it->second.shape != tensor->shape())
      throw InputError(file.string(), "weight '" + prefix + name + "' is missing or of another shape");
    found.emplace_back(tensor, &it->second);
  }
  // Uploaded only once all were found: a refused file changes nothing.
  for (auto& [tensor, host] : found) tensor->upload(host->data);
}

std::map<std::string, std::vector<int64_t>> weightShapes(Model& model, const std::string& prefix) {
  std::map<std::string, std::vector<int64_t>> shapes;
  for (const auto& [name, tensor] : model.namedParameters()) shapes[prefix + name] = tensor->shape();
  return shapes;
}

}  // namespace tuv
