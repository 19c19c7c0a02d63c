// Device selection as a pure function over DeviceInfo lists, so it is tested on fabricated
// devices without any GPU.

#include <vulkan/vulkan_core.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <optional>

#include <fmt/format.h>

#include "lidarq/devices.hpp"

namespace lidarq {

const char* to_string(DeviceType t) {
  switch (t) {
    case DeviceType::discrete_gpu: return "discrete GPU";
    case DeviceType::integrated_gpu: return "integrated GPU";
    case DeviceType::virtual_gpu: return "virtual GPU";
    case DeviceType::cpu: return "CPU";
    case DeviceType::other: break;
  }
  return "other";
}

bool DeviceInfo::subgroup_arithmetic() const {
  const uint32_t needed = VK_SUBGROUP_FEATURE_BASIC_BIT | VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
  return (subgroup_operations & needed) == needed &&
         (subgroup_stages & VK_SHADER_STAGE_COMPUTE_BIT) != 0;
}

std::string DeviceInfo::api_string() const {
  return fmt::format("{}.{}.{}", VK_API_VERSION_MAJOR(api_version),
                     VK_API_VERSION_MINOR(api_version), VK_API_VERSION_PATCH(api_version));
}

namespace {

// Higher is better; the automatic choice takes the highest.
int type_rank(DeviceType t) {
  switch (t) {
    case DeviceType::discrete_gpu: return 4;
    case DeviceType::integrated_gpu: return 3;
    case DeviceType::virtual_gpu: return 2;
    case DeviceType::cpu: return 1;
    case DeviceType::other: break;
  }
  return 0;
}

std::string label(const DeviceInfo& d) {
  std::string s = fmt::format("[{}] {}", d.index, d.name);
  if (!d.driver_info.empty()) s += fmt::format(" ({})", d.driver_info);
  return s;
}

// Why a device can never run lidarq, or nullopt when it can.
std::optional<std::string> unusable(const DeviceInfo& d) {
  if (d.api_version < VK_API_VERSION_1_1)
    return fmt::format("Vulkan {}, 1.1 required", d.api_string());
  if (!d.has_compute_queue) return std::string("no compute queue");
  return std::nullopt;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool is_index(const std::string& s) {
  return !s.empty() && s.size() < 9 &&
         std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

Error no_device(const std::string& what, const std::vector<std::string>& reasons) {
  std::string message = what;
  for (const auto& r : reasons) message += "; " + r;
  return fail(Errc::no_device, message);
}

}  // namespace

Result<Selection> select_device(const std::vector<DeviceInfo>& devices,
                                const std::string& selector) {
  if (devices.empty()) return fail(Errc::no_device, "no Vulkan device found");
  const bool by_index = is_index(selector);
  const int wanted = by_index ? std::atoi(selector.c_str()) : -1;
  if (by_index && wanted >= static_cast<int>(devices.size()))
    return fail(Errc::no_device, fmt::format("device index {} out of range: {} device(s)",
                                             wanted, devices.size()));
  const std::string needle = lower(selector);

  // First pass: what excludes each device; the best of the rest wins.
  std::vector<std::optional<std::string>> excluded(devices.size());
  int best = -1;
  for (std::size_t i = 0; i < devices.size(); ++i) {
    const DeviceInfo& d = devices[i];
    if (auto why = unusable(d)) {
      excluded[i] = "rejected: " + *why;
    } else if (by_index && static_cast<int>(i) != wanted) {
      excluded[i] = fmt::format("not index {}", wanted);
    } else if (!by_index && !needle.empty() && lower(d.name).find(needle) == std::string::npos) {
      excluded[i] = fmt::format("name does not match '{}'", selector);
    } else if (best < 0 || type_rank(d.type) > type_rank(devices[best].type)) {
      best = static_cast<int>(i);
    }
  }

  Selection selection;
  selection.index = best;
  for (std::size_t i = 0; i < devices.size(); ++i) {
    const DeviceInfo& d = devices[i];
    std::string why;
    if (excluded[i]) {
      why = *excluded[i];
    } else if (static_cast<int>(i) == best) {
      why = selector.empty() ? fmt::format("selected: type {}, the best available",
                                           to_string(d.type))
                             : fmt::format("selected: matches '{}'", selector);
    } else {
      why = fmt::format("type {}, {} preferred", to_string(d.type),
                        to_string(devices[best].type));
      if (d.type == devices[best].type) why = fmt::format("type {}, a lower index preferred",
                                                          to_string(d.type));
    }
    selection.reasons.push_back(label(d) + ": " + why);
  }
  if (best < 0)
    return no_device(selector.empty() ? std::string("no usable Vulkan device")
                                      : fmt::format("no usable Vulkan device for '{}'", selector),
                     selection.reasons);
  return selection;
}

std::string device_selector(const std::string& requested) {
  if (!requested.empty()) return requested;
  const char* env = std::getenv("LIDARQ_DEVICE");
  return env ? std::string(env) : std::string();
}

}  // namespace lidarq
