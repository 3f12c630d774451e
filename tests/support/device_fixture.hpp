#pragma once
// The OpenCL devices the kernel tests and benchmarks run on: opened once per process and spec,
// and the warm-up before anything is timed.
#include <string>

#include "host/runtime/opencl.hpp"

namespace tuv::support {

// Device `which` (modulo how many there are) of those `spec` selects (see selectDevices).
// The tests ask for "all" (they run with POCL_DEVICES="pthread pthread"); the benchmarks for
// effectiveDeviceSpec(""), so TUV_DEVICES picks their device.
Device& fixtureDevice(const std::string& spec, int which = 0);
size_t fixtureDeviceCount(const std::string& spec);
// Releases the devices opened so far, before exit: Oclgrind's runtime frees its per-thread state
// before static destructors run, so a context released by one of them writes to freed memory.
void releaseFixtureDevices();

// Runs `call` (which waits for its device) once before anything is timed: the programs are
// built, PoCL compiles a work-group function per local size at the first enqueue, and the
// buffers are allocated.
template <class Call>
void warmUp(Call&& call) {
  call();
}

}  // namespace tuv::support
