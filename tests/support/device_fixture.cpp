#include "tests/support/device_fixture.hpp"

#include <map>
#include <memory>
#include <mutex>
#include <vector>

namespace tuv::support {

namespace {
std::mutex mutex;
std::map<std::string, std::vector<std::shared_ptr<Device>>> devices;

const std::vector<std::shared_ptr<Device>>& opened(const std::string& spec) {
  std::lock_guard<std::mutex> lock(mutex);
  auto it = devices.find(spec);
  if (it == devices.end()) it = devices.emplace(spec, openDevices(spec)).first;
  return it->second;
}
}  // namespace

Device& fixtureDevice(const std::string& spec, int which) {
  const auto& d = opened(spec);
  return *d.at(which % d.size());
}

size_t fixtureDeviceCount(const std::string& spec) { return opened(spec).size(); }

void releaseFixtureDevices() {
  std::lock_guard<std::mutex> lock(mutex);
  devices.clear();
}

}  // namespace tuv::support
