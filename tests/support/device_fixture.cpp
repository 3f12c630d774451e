#include "tests/support/device_fixture.hpp"

#include <map>
#include <memory>
#include <mutex>
#include <vector>

namespace tuv::support {

namespace {
const std::vector<std::shared_ptr<Device>>& opened(const std::string& spec) {
  static std::mutex mutex;
  static std::map<std::string, std::vector<std::shared_ptr<Device>>> devices;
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

}  // namespace tuv::support
