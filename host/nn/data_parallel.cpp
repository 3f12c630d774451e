#include "host/nn/data_parallel.hpp"

#include "host/core/errors.hpp"
#include "host/core/parallel.hpp"

namespace tuv {

DataParallel::DataParallel(const std::vector<Device*>& devices, const MakeModel& make, int shards,
                           const AdamOptions& options)
    : shards_(shards) {
  if (devices.empty()) throw Error("data parallel: no device");
  if (shards < 1) throw Error("data parallel: at least one shard");
  for (Device* d : devices) {
    Replica r;
    r.pool = std::make_unique<TensorPool>(*d);
    r.model = make(*r.pool);
    replicas_.push_back(std::move(r));
  }
  Model& main = model();
  if (shards_ > 1)
    for (Tensor* p : main.parameters()) sum_.emplace_back(*replicas_[0].pool, p->shape());
  adam_ = std::make_unique<Adam>(*replicas_[0].pool, options, main.parameters());
  broadcastWeights();
}

void DataParallel::broadcastWeights() {
  if (replicas_.size() < 2) return;
  std::vector<std::vector<float>> weights;
  for (Tensor* p : model().parameters()) weights.push_back(p->download());
  for (size_t r = 1; r < replicas_.size(); ++r) {
    const std::vector<Tensor*> params = replicas_[r].model->parameters();
    for (size_t i = 0; i < params.size(); ++i) params[i]->upload(weights[i]);
  }
}

void DataParallel::step(const ComputeShard& compute) {
  if (shards_ == 1) {
    compute(model(), 0);
    adam_->step(model().gradients());
    return;
  }
  // Every shard's gradients on the host, computed by its device's thread.
  const size_t devices = replicas_.size();
  std::vector<std::vector<std::vector<float>>> shardGradients(shards_);
  onThreads(devices, [&](size_t d) {
    for (int s = static_cast<int>(d); s < shards_; s += static_cast<int>(devices)) {
      compute(*replicas_[d].model, s);
      for (Tensor* g : replicas_[d].model->gradients()) shardGradients[s].push_back(g->download());
    }
  });
  // Added in shard order: the same bits whichever device ran which shard.
  for (size_t i = 0; i < sum_.size(); ++i) {
    std::vector<float> total = shardGradients[0][i];
    for (int s = 1; s < shards_; ++s)
      for (size_t k = 0; k < total.size(); ++k) total[k] += shardGradients[s][i][k];
    sum_[i].upload(total);
  }
  std::vector<Tensor*> sums;
  for (Tensor& t : sum_) sums.push_back(&t);
  adam_->step(sums);
  broadcastWeights();
}

void DataParallel::save(Checkpoint& checkpoint) {
  saveWeights(model(), checkpoint);
  adam_->save(checkpoint);
}

void DataParallel::load(const Checkpoint& checkpoint, const fs::path& file) {
  std::map<std::string, std::vector<int64_t>> expected = weightShapes(model());
  expected.merge(adam_->stateShapes());
  checkCheckpointShapes(file, checkpoint, expected);
  adam_->load(checkpoint, file);
  loadWeights(model(), checkpoint, file);
  broadcastWeights();
}

}  // namespace tuv
