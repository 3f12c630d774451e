#pragma once
// Running another program (the DensePose dump reader, sbatch): argv as given, no shell, its
// stdout and stderr into a file.
#include <string>
#include <vector>

#include "host/core/files.hpp"

namespace tuv {

// Runs argv[0] (a path, or a name looked up on PATH) and waits; its exit status (128 + the signal
// when killed). Error naming the program when it cannot be started.
int runProcess(const std::vector<std::string>& argv, const fs::path& output);

// The Python that runs the embedded scripts (the DensePose dump reader, tuv bench's PyTorch
// baselines): $TUV_PYTHON, else Debian's /usr/bin/python3 (where python3-torch installs).
std::string pythonInterpreter();

// The last non-empty line of a file ("" when none).
std::string lastLineOf(const fs::path& file);

}  // namespace tuv
