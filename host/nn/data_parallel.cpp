#include "host/nn/data_parallel.hpp"

#include "host/core/errors.hpp"
#include "host/core/parallel.hpp"

namespace tuv {

DataParallel::DataParallel(int items, int shards) : items_(items), shards_(shards) {
  if (shards < 1 || shards > items)
    throw Error("data parallel: " + std::to_string(shards) + " shards of " + std::to_string(items) +
                " items (1 to the items)");
}

void DataParallel::step(const Compute& compute, const ModelsOf& models, const std::function<void()>& apply) const {
  if (shards_ == 1) {  // nothing leaves the device
    compute(0);
    apply();
    return;
  }
  onThreads(size_t(shards_), [&](size_t s) { compute(int(s)); });
  // Added in shard order, each weighted by its share: the same bits whichever device ran which shard.
  const std::vector<Model*> into = models(0);
  for (size_t m = 0; m < into.size(); ++m) {
    std::vector<Tensor*> sum = into[m]->gradients();
    for (size_t k = 0; k < sum.size(); ++k) {
      std::vector<float> total(sum[k]->count(), 0.0f);
      for (int s = 0; s < shards_; ++s) {
        const std::vector<float> part = models(s)[m]->gradients()[k]->download();
        const float share = static_cast<float>(this->share(s));
        for (size_t i = 0; i < total.size(); ++i) total[i] += share * part[i];
      }
      sum[k]->upload(total);
    }
  }
  apply();
  broadcast(models);
}

void DataParallel::broadcast(const ModelsOf& models) const {
  if (shards_ == 1) return;
  const std::vector<Model*> from = models(0);
  for (size_t m = 0; m < from.size(); ++m) {
    const std::vector<Tensor*> source = from[m]->parameters();
    std::vector<std::vector<float>> weights;
    for (Tensor* p : source) weights.push_back(p->download());
    for (int s = 1; s < shards_; ++s) {
      const std::vector<Tensor*> target = models(s)[m]->parameters();
      for (size_t i = 0; i < target.size(); ++i) target[i]->upload(weights[i]);
    }
  }
}

}  // namespace tuv
