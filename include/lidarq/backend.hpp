#pragma once
// The scoring backends, and what `auto` picks on this machine. The names ("auto", "reference",
// "cpu", "vulkan") are for parsing options and printing records only; code compares the enum.

#include <string>
#include <string_view>
#include <vector>

#include "lidarq/devices.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// A scorer backend, or `automatic` (spelled "auto"): choose_backend decides.
enum class Backend { automatic, reference, cpu, vulkan };

/// The backend's name as --backend spells it.
const char* to_string(Backend backend);
/// The backend a name spells; invalid_argument naming the choices for any other name.
Result<Backend> parse_backend(std::string_view name);
/// Every name parse_backend accepts, "auto" first (for help texts).
std::vector<std::string> backend_names();

/// What a request for a backend became, and why, in words a record can carry.
struct BackendChoice {
  Backend requested = Backend::automatic;
  Backend backend = Backend::cpu;  // never automatic
  /// One line: "auto: NVIDIA H100 (discrete GPU)", "auto: llvmpipe is a CPU device; cpu backend
  /// is faster there", "requested".
  std::string reason;
  /// Set when the choice is not what the request named: a device selector that matches no
  /// usable device under `auto` (the scorers print it once, as for a fallback).
  std::string warning;
};

/// The choice for `requested` on a machine with `devices` (list_devices()) and a device
/// `selector` (device_selector()): an explicit backend is taken as it is; `auto` takes `vulkan`
/// when select_device picks a hardware device (discrete, integrated or virtual GPU) or when a
/// selector names a device, else `cpu` (no device, or only lavapipe, where the cpu backend is
/// about 5x faster: bench/RESULTS.md). Pure, so it is tested on fabricated devices.
BackendChoice choose_backend(Backend requested, const std::vector<DeviceInfo>& devices,
                             const std::string& selector);

/// choose_backend on this machine's devices; a machine where Vulkan cannot even list its
/// devices has none (the reason says why).
BackendChoice resolve_backend(Backend requested, const std::string& selector);

}  // namespace lidarq
