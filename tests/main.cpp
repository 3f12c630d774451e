#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>
#include <cstdlib>

#include "tests/support/device_fixture.hpp"

// Two PoCL CPU devices unless told otherwise: multi-device code is tested without a GPU.
int main(int argc, char** argv) {
  setenv("POCL_DEVICES", "pthread pthread", 0);
  const int failed = Catch::Session().run(argc, argv);
  tuv::support::releaseFixtureDevices();
  return failed;
}
