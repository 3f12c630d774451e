// tuv devices: the OpenCL devices found, with the index that --devices takes.
#include <cstdio>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "host/core/files.hpp"
#include "host/runtime/opencl.hpp"

namespace tuv::cli {

Command addDevicesCommand(CLI::App& root) {
  auto* app = addCommand(root, "devices", "the OpenCL devices found (index for --devices, platform, name, ...)");
  auto json = std::make_shared<std::string>();
  app->add_option("--json", *json, "also write the list as JSON to this file");
  return {app, [json] {
            const auto devices = listDevices();
            if (devices.empty()) {
              std::fprintf(stderr,
                           "tuv: error: no OpenCL device found (install pocl-opencl-icd, or a GPU driver's ICD)\n");
              return 1;
            }
            std::printf("%-5s %-28s %-44s %-5s %4s %9s  %s\n", "index", "platform", "name", "type", "CUs", "memory",
                        "OpenCL C");
            nlohmann::json list = nlohmann::json::array();
            for (const auto& d : devices) {
              std::printf("%-5d %-28.28s %-44.44s %-5s %4u %7.1f G  %s\n", d.index, d.platform.c_str(), d.name.c_str(),
                          d.type.c_str(), d.computeUnits, d.globalMemory / double(1 << 30), d.clcVersion.c_str());
              list.push_back({{"index", d.index},
                              {"platform", d.platform},
                              {"name", d.name},
                              {"type", d.type},
                              {"compute_units", d.computeUnits},
                              {"global_memory_bytes", d.globalMemory},
                              {"driver", d.driver},
                              {"version", d.version},
                              {"opencl_c", d.clcVersion}});
            }
            if (!json->empty()) writeFileAtomic(*json, list.dump(2) + "\n");
            return 0;
          }};
}

}  // namespace tuv::cli
