// Backend names and the `auto` choice (lidarq/backend.hpp).

#include "lidarq/backend.hpp"

#include <fmt/format.h>

#include <array>

namespace lidarq {

namespace {

constexpr std::array kBackends = {Backend::automatic, Backend::reference, Backend::cpu,
                                  Backend::vulkan};

bool hardware(DeviceType type) {
  return type == DeviceType::discrete_gpu || type == DeviceType::integrated_gpu ||
         type == DeviceType::virtual_gpu;
}

}  // namespace

const char* to_string(Backend backend) {
  switch (backend) {
    case Backend::automatic: return "auto";
    case Backend::reference: return "reference";
    case Backend::cpu: return "cpu";
    case Backend::vulkan: return "vulkan";
  }
  return "?";
}

Result<Backend> parse_backend(std::string_view name) {
  for (Backend b : kBackends)
    if (name == to_string(b)) return b;
  return fail(Errc::invalid_argument, fmt::format("unknown backend '{}' (choose from: {})", name,
                                                  fmt::join(backend_names(), ", ")));
}

std::vector<std::string> backend_names() {
  std::vector<std::string> names;
  for (Backend b : kBackends) names.emplace_back(to_string(b));
  return names;
}

BackendChoice choose_backend(Backend requested, const std::vector<DeviceInfo>& devices,
                             const std::string& selector) {
  BackendChoice choice{requested, requested, "requested", {}};
  if (requested != Backend::automatic) return choice;
  choice.backend = Backend::cpu;
  if (devices.empty()) {
    choice.reason = "auto: no Vulkan device; cpu backend";
    return choice;
  }
  auto picked = select_device(devices, selector);
  if (!picked) {
    choice.reason = selector.empty()
                        ? "auto: no usable Vulkan device; cpu backend"
                        : fmt::format("auto: no Vulkan device matches '{}'; cpu backend", selector);
    // A named device that is not there is a typo or a missing driver: say so, not only in
    // the records.
    if (!selector.empty())
      choice.warning = fmt::format("no usable Vulkan device matches '{}' ({}); scoring on the cpu backend",
                                   selector, picked.error().message);
    return choice;
  }
  const DeviceInfo& d = devices[static_cast<std::size_t>(picked->index)];
  if (!selector.empty()) {
    // Naming a device is asking for the Vulkan backend on it, lavapipe included.
    choice.backend = Backend::vulkan;
    choice.reason = fmt::format("auto: {} ({}), selected by '{}'", d.name, to_string(d.type),
                                selector);
  } else if (hardware(d.type)) {
    choice.backend = Backend::vulkan;
    choice.reason = fmt::format("auto: {} ({})", d.name, to_string(d.type));
  } else {
    choice.reason = fmt::format("auto: {} is a {} device; cpu backend is faster there",
                                d.driver_name.empty() ? d.name : d.driver_name,
                                to_string(d.type));
  }
  return choice;
}

BackendChoice resolve_backend(Backend requested, const std::string& selector) {
  if (requested != Backend::automatic) return choose_backend(requested, {}, selector);
  auto devices = list_devices();
  if (devices) return choose_backend(requested, *devices, selector);
  BackendChoice choice{requested, Backend::cpu, "", {}};
  choice.reason = fmt::format("auto: no Vulkan device ({}); cpu backend", devices.error().message);
  return choice;
}

}  // namespace lidarq
