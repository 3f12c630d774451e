#pragma once
// IUV files: the 8-bit DensePose PNG (interchange; on disk B = I, G = U*255, R = V*255) and the
// lossless NumPy .npy (H x W x 3 float32, channels I, U, V; I = 0 where invalid) that
// `numpy.load` opens in one line. Every reader names the file in its errors.
#include <string>

#include "host/core/files.hpp"
#include "host/core/uvmap.hpp"

namespace tuv {

UvMap readIuvPng(const fs::path& path);
void writeIuvPng(const fs::path& path, const UvMap& uv);  // atomic
UvMap readIuvNpy(const fs::path& path);
void writeIuvNpy(const fs::path& path, const UvMap& uv);  // atomic

// By extension: .npy is lossless, anything else is read as a DensePose image.
UvMap readIuv(const fs::path& path);

bool isIuvFile(const fs::path& path);

// Any float32 image (CV_32FC1..4) as an H x W x C .npy, atomically (for Python users and tools).
void writeFloatNpy(const fs::path& path, const cv::Mat& image);

}  // namespace tuv
