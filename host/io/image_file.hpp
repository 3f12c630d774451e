#pragma once
// Reading one image file with errors that name it. Every image reader of the project goes
// through here, so a missing, truncated or undecodable file always fails the same way.
#include <opencv2/core.hpp>

#include "host/core/files.hpp"

namespace tuv {

// As stored (cv::IMREAD_UNCHANGED). Throws InputError: "no such file", "truncated PNG",
// "cannot decode image".
cv::Mat readImage(const fs::path& path);

}  // namespace tuv
