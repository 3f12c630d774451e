#pragma once
// What one replica of the trainer (Trainer::Replica) holds at once, counted from the shapes
// before anything is allocated, so that `tuv train` refuses a network larger than memory instead
// of meeting the OOM killer or a failed allocation inside the OpenCL driver half-way.
#include <cstdint>

#include "host/networks/trainer.hpp"

namespace tuv {

struct ReplicaMemory {
  uint64_t parameters = 0;     // G and D_s, D_t, D_img: weights, gradients, Adam's two moments, the host's copy
  uint64_t activations = 0;    // the forward state backward keeps, and as much again of gradients
  uint64_t columns = 0;        // one convolution's im2col panels at a time
  uint64_t data = 0;           // the frames on the device: raw IUV, P^f, and v3's images
  uint64_t hostCopy = 0;       // what the host keeps itself beside a GPU: the frames, a copy of the weights
  uint64_t largestBuffer = 0;  // the largest single tensor among them
  uint64_t total() const { return parameters + activations + columns + data; }  // on its device
};

// The process and its OpenCL driver, once whatever the replicas.
uint64_t trainingProcessBytes();

// `options` resolved; `triplets` the replica's share of a batch; `framePixels` the training
// frames' pixels, summed (at TrainOptions::every).
ReplicaMemory replicaMemory(const TrainOptions& options, int triplets, int64_t framePixels);

}  // namespace tuv
