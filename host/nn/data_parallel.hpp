#pragma once
// Data-parallel training: each batch of `items` items is cut into a fixed number of shards of
// whole items, and shard s runs on a replica of its own of the models (on whichever device the
// caller put it), each shard on its own thread. At each sync point every shard computes its
// gradients, the host adds them in shard order, each weighted by the shard's share of the batch,
// the optimizer steps on shard 0's models, and their weights go to the other shards. So the
// bits depend on the number of shards, never on the devices: two shards on one device give the
// same bits as on two (tests/nn/test_training.cpp, tests/networks/test_trainer.cpp).
//
// With one shard nothing leaves the device: the optimizer takes the replica's gradients as they
// are. With more, each sync point downloads every shard's gradients and uploads their sum and
// the weights (OpenCL buffers cannot be shared between the devices' contexts).
#include <functional>
#include <vector>

#include "host/nn/model.hpp"

namespace tuv {

class DataParallel {
 public:
  DataParallel(int items, int shards);  // Error unless 1 <= shards <= items

  int shards() const { return shards_; }
  // Shard s takes the batch's items [first(s), first(s) + count(s)), a share count / items.
  int first(int shard) const { return items_ * shard / shards_; }
  int count(int shard) const { return first(shard + 1) - first(shard); }
  double share(int shard) const { return double(count(shard)) / items_; }

  // Fills the gradients of models(shard) (overwriting them) with the mean gradient of the
  // shard's items, as if they were the whole batch.
  using Compute = std::function<void(int shard)>;
  using ModelsOf = std::function<std::vector<Model*>(int shard)>;  // the same models, in order
  // One sync point: compute() on every shard, the batch gradient into shard 0's models, apply()
  // there (an optimizer step on their gradients), and their weights to the other shards.
  void step(const Compute& compute, const ModelsOf& models, const std::function<void()>& apply) const;
  void broadcast(const ModelsOf& models) const;  // shard 0's weights to the others (after a load)

 private:
  int items_, shards_;
};

}  // namespace tuv
