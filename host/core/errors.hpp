#pragma once
// The three kinds of failure the command line tells apart (cli/main.cpp):
//   UsageError  - the user asked for something malformed (exit 2);
//   InputError  - a file is missing or bad; the message names the file (exit 1);
//   Error       - anything else at run time, e.g. an OpenCL failure (exit 1).
// An InputError stops a multi-device run at once: another device would fail the same way.
#include <stdexcept>
#include <string>

namespace tuv {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct UsageError : Error {
  using Error::Error;
};

struct InputError : Error {
  InputError(const std::string& file, const std::string& problem) : Error(file + ": " + problem), file(file) {}
  std::string file;
};

}  // namespace tuv
