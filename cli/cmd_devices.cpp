// kiln devices: every Vulkan device, the limits kiln relies on, and why any is unusable.
#include <cstdio>
#include <memory>

#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

void add_devices_command(CLI::App& app, Action& action) {
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("devices", "list Vulkan devices, their limits, and why any is unusable");
  cmd->add_flag("--json", *json, "print the list as JSON");
  cmd->callback([json, &action] {
    action = [json] {
      auto devices = list_devices(false);
      if (devices.empty())
        throw Error(ExitCode::DeviceFailure,
                    "no Vulkan device found. On a machine without a GPU install Mesa's CPU driver lavapipe "
                    "(Debian/Ubuntu: apt-get install mesa-vulkan-drivers)");
      const gpu::DeviceInfo* best = gpu::preferred_device(devices);
      if (*json) {
        std::fputs(devices_json(devices).c_str(), stdout);
        return best ? 0 : static_cast<int>(ExitCode::DeviceFailure);
      }
      for (const auto& d : devices) {
        const auto& l = d.limits;
        std::printf("[%u] %s%s\n", d.index, d.name.c_str(), &d == best ? "  (default)" : "");
        std::printf("    type %s, Vulkan %s, driver %s\n", d.type.c_str(), d.api_version.c_str(), d.driver.c_str());
        std::printf(
            "    storage buffer binding %s, workgroup %u invocations, push constants %u B, image %u px,\n"
            "    device-local heap %s, compute timestamps %s\n",
            human_bytes(double(l.max_storage_buffer_range)).c_str(), l.max_workgroup_invocations, l.max_push_constants,
            l.max_image_dimension_2d, human_bytes(double(l.device_local_heap)).c_str(),
            l.timestamp_period_ns > 0 ? "yes" : "no");
        std::printf("    %s\n", d.usable ? "usable" : ("unusable: " + d.why_unusable).c_str());
      }
      return best ? 0 : static_cast<int>(ExitCode::DeviceFailure);
    };
  });
}

}  // namespace kiln::cli
