#pragma once
// Raw UVs from today's DensePose: detectron2's `apply_net.py dump` files. The dump is a
// pickle of torch tensors and detectron2 classes, so it is read by a small Python module
// (host/io/densepose_dump.py, embedded in the binary, run with /usr/bin/python3 and Debian's
// python3-torch) whose restricted unpickler refuses every class a dump does not hold: a pickle
// can run code, and none of the user's file is ever loaded with plain pickle.load. Here: what it
// read, each detection pasted into its frame as detectron2 places it, and the person to follow.
#include <string>
#include <vector>

#include "host/core/files.hpp"
#include "host/core/uvmap.hpp"

namespace tuv {

struct DensePoseDetection {
  double score = 0;
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // pred_boxes_XYXY, frame pixels
  UvMap chart;                            // the box-sized labels and U, V
  double area() const { return (x1 - x0) * (y1 - y0); }
};

struct DensePoseImage {
  std::string fileName;  // as the dump holds it (apply_net's input path)
  std::vector<DensePoseDetection> detections;
};

// The dump's images in its order. InputError naming `dump` for a file refused (another class, a
// malformed entry, not a dump) or when Python or torch is missing; TUV_PYTHON overrides the
// interpreter (default /usr/bin/python3). Also refused: a dump whose reading would hold more than
// `memory` bytes (`memorySource` says whose limit: "allowed by TUV_MEMORY_LIMIT"), or more than its
// file can hold (an expanded view, a storage that inflates).
std::vector<DensePoseImage> readDensePoseDump(const fs::path& dump, uint64_t memory, const std::string& memorySource);

// Where detectron2 draws a detection's chart in the frame: at the box's corner truncated to
// integers (its make_int_box), chart-sized. May cross the frame's border.
cv::Rect chartPlacement(const DensePoseDetection& d);
// `d` pasted into an empty width x height IUV, clipped at the border.
UvMap pasteDetection(const DensePoseDetection& d, int width, int height);

// Which detection is the person (--person): the largest box, then in each frame the one that
// overlaps the previous frame's pick most (the largest again when none does); the best score in
// each frame; or the K-th detection (dump order: detectron2 sorts by score).
struct PersonChoice {
  enum class Kind { Largest, Best, Index } kind = Kind::Largest;
  int index = 0;
  static PersonChoice parse(const std::string& text);  // UsageError naming --person
};
// Per image, the index of its person's detection; -1 where it has none (or no K-th).
std::vector<int> choosePersons(const std::vector<DensePoseImage>& images, const PersonChoice& choice);

}  // namespace tuv
