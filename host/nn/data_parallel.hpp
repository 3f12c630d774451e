#pragma once
// Data-parallel training steps over several devices. A batch is cut into a fixed
// number of shards; shard s runs on device s mod D, every device on its own thread with its own
// replica of the model. The shards' gradients are added on the host in shard order, Adam steps
// on replica 0, and its new weights go to the other replicas. The arithmetic depends on the
// number of shards, never on the number of devices: one device running both shards of a batch
// gives the same bits as two devices running one each (tests/test_nn_training.cpp).
//
// With one shard nothing leaves the device: Adam takes the replica's gradients as they are.
// With more, each step downloads every shard's gradients and uploads their sum and the weights
// (OpenCL buffers cannot be shared between the devices' contexts).
#include <functional>
#include <memory>
#include <vector>

#include "host/nn/adam.hpp"
#include "host/nn/model.hpp"

namespace tuv {

class DataParallel {
 public:
  using MakeModel = std::function<std::unique_ptr<Model>(TensorPool& pool)>;
  // Fills the replica's gradients (overwriting them) with shard `shard`'s share of the batch
  // gradient: the loss of its part of the batch, weighted so that the shares add up to the
  // batch's loss (e.g. a mean over the batch: the shard's mean times its share of the items).
  using ComputeShard = std::function<void(Model& replica, int shard)>;

  // `make` builds one replica per device; replica 0's weights are copied to the others.
  DataParallel(const std::vector<Device*>& devices, const MakeModel& make, int shards, const AdamOptions& options);
  void step(const ComputeShard& compute);

  int shards() const { return shards_; }
  int devices() const { return static_cast<int>(replicas_.size()); }
  Model& model() { return *replicas_[0].model; }  // replica 0, which holds the weights
  Adam& optimizer() { return *adam_; }

  // Weights ("<name>") and Adam's state ("adam.*") in a checkpoint and back; load() refuses a
  // checkpoint with missing, extra or other-shaped tensors (InputError naming `file`) and then
  // copies the weights to every replica.
  void save(Checkpoint& checkpoint);
  void load(const Checkpoint& checkpoint, const fs::path& file);

 private:
  struct Replica {
    std::unique_ptr<TensorPool> pool;
    std::unique_ptr<Model> model;
  };
  void broadcastWeights();

  std::vector<Replica> replicas_;
  int shards_;
  std::vector<Tensor> sum_;  // on replica 0: the batch gradient, when there are several shards
  std::unique_ptr<Adam> adam_;
};

}  // namespace tuv
