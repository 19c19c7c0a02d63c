// `lidarq devices`: every Vulkan device with the limits the scorer cares about, which one
// lidarq would pick (honouring --device and LIDARQ_DEVICE) with the reason for each, and what
// `--backend auto` (the default) picks and why.

#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "commands.hpp"
#include "lidarq/backend.hpp"
#include "lidarq/devices.hpp"
#include "record.hpp"

namespace lidarq::cli {

namespace {

struct DevicesOptions {
  bool json = false;
  std::string device;
};

Json device_json(const DeviceInfo& d, const Selection& sel) {
  const bool picked = d.index == sel.index;
  const std::size_t i = static_cast<std::size_t>(d.index);
  return Json{{"index", d.index},
              {"name", d.name},
              {"type", to_string(d.type)},
              {"driver_name", d.driver_name},
              {"driver_info", d.driver_info},
              {"api_version", d.api_string()},
              {"vendor_id", d.vendor_id},
              {"device_id", d.device_id},
              {"subgroup_size", d.subgroup_size},
              {"subgroup_arithmetic", d.subgroup_arithmetic()},
              {"max_shared_memory", d.max_shared_memory},
              {"max_workgroup_invocations", d.max_workgroup_invocations},
              {"max_workgroup_size", d.max_workgroup_size},
              {"max_workgroup_count", d.max_workgroup_count},
              {"max_storage_buffer_range", d.max_storage_buffer_range},
              {"max_texel_buffer_elements", d.max_texel_buffer_elements},
              {"float_texel_buffers", d.float_texel_buffers},
              {"shader_float64", d.shader_float64},
              {"timestamps", d.timestamps},
              {"timestamp_period_ns", d.timestamp_period},
              {"compute_queue", d.has_compute_queue},
              {"picked", picked},
              {"reason", i < sel.reasons.size() ? sel.reasons[i] : ""}};
}

void print_text(const std::vector<DeviceInfo>& devices, const Selection& sel,
                const std::string& selector) {
  for (const auto& d : devices) {
    const std::size_t i = static_cast<std::size_t>(d.index);
    fmt::print("[{}] {} ({}){}\n", d.index, d.name, to_string(d.type),
               d.index == sel.index ? "  <- picked" : "");
    fmt::print("    driver {} {}, Vulkan {}, vendor 0x{:04x} device 0x{:04x}\n",
               d.driver_name.empty() ? "(unnamed)" : d.driver_name, d.driver_info,
               d.api_string(), d.vendor_id, d.device_id);
    fmt::print("    subgroup size {}, arithmetic subgroup ops in compute: {}\n", d.subgroup_size,
               d.subgroup_arithmetic() ? "yes" : "no (shared-memory reduction)");
    fmt::print("    shared memory {} B, workgroup {} invocations max, size {}x{}x{}\n",
               d.max_shared_memory, d.max_workgroup_invocations, d.max_workgroup_size[0],
               d.max_workgroup_size[1], d.max_workgroup_size[2]);
    fmt::print("    storage buffer range {} B, float64 {}, timestamps {}\n",
               d.max_storage_buffer_range, d.shader_float64 ? "yes" : "no",
               d.timestamps ? fmt::format("yes ({} ns/tick)", d.timestamp_period) : "no");
    // The kernels read a frame through texel views where both hold (shaders/README.md).
    fmt::print("    texel buffers {} elements max, float formats: {}\n",
               d.max_texel_buffer_elements, d.float_texel_buffers ? "yes" : "no");
    if (i < sel.reasons.size()) fmt::print("    {}\n", sel.reasons[i]);
  }
  if (sel.index >= 0)
    fmt::print("picked: [{}] {} ({})\n", sel.index, devices[static_cast<std::size_t>(sel.index)].name,
               selector.empty() ? "best device; override with --device or LIDARQ_DEVICE"
                                : "selector '" + selector + "'");
}

Json choice_json(const BackendChoice& c) {
  return Json{{"backend", to_string(c.backend)}, {"reason", c.reason}};
}

// "--backend auto picks cpu: auto: llvmpipe is a CPU device; ..."
std::string choice_line(const BackendChoice& c) {
  return fmt::format("--backend auto picks {}: {}", to_string(c.backend), c.reason);
}

int run_devices(const DevicesOptions& o) {
  const std::string selector = device_selector(o.device);
  auto devices = list_devices();
  if (!devices || devices->empty()) {
    const BackendChoice c = resolve_backend(Backend::automatic, selector);
    if (o.json)
      std::cout << Json{{"devices", Json::array()}, {"auto", choice_json(c)}}.dump(2) << '\n';
    else
      fmt::print("{}\n", choice_line(c));
    return failed(!devices ? "no Vulkan devices: " + devices.error().message +
                                 " (is a Vulkan driver installed? lavapipe: mesa-vulkan-drivers)"
                           : "no Vulkan devices: the loader found none (is a Vulkan driver "
                             "installed? lavapipe: mesa-vulkan-drivers)");
  }
  const BackendChoice automatic = choose_backend(Backend::automatic, *devices, selector);
  auto sel = select_device(*devices, selector);
  // Still list the devices when none fits, so the user sees what is there.
  const Selection shown = sel ? *sel : Selection{};
  if (o.json) {
    Json list = Json::array();
    for (const auto& d : *devices) list.push_back(device_json(d, shown));
    Json out{{"devices", list}, {"selector", selector}};
    out["picked"] = sel ? Json(sel->index) : Json(nullptr);
    out["auto"] = choice_json(automatic);
    if (!sel) out["error"] = sel.error().message;
    std::cout << out.dump(2) << '\n';
  } else {
    print_text(*devices, shown, selector);
    fmt::print("{}\n", choice_line(automatic));
  }
  if (!sel) return failed(sel.error().message);
  return kExitOk;
}

}  // namespace

Command add_devices_command(CLI::App& parent) {
  auto o = std::make_shared<DevicesOptions>();
  CLI::App* app = parent.add_subcommand(
      "devices", "List the Vulkan devices, their limits, which one lidarq would use, and what "
                 "--backend auto picks");
  app->add_flag("--json", o->json, "Print JSON instead of text");
  app->add_option("--device", o->device,
                  "Selector to try: an index or a name substring (default: $LIDARQ_DEVICE, "
                  "else the best device)");
  app->footer("Exit status: 0 a device would be picked, 1 no Vulkan loader or device, or none "
              "matches the selector.");
  return {app, [o] { return run_devices(*o); }};
}

}  // namespace lidarq::cli
