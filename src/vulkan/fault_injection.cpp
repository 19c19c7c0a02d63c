#include "vulkan/fault_injection.hpp"

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string_view>

#include <fmt/format.h>

namespace lidarq::vk {

namespace {

constexpr int kPoints = 5;

struct PointName {
  FaultPoint point;
  const char* name;  // in a spec
  const char* call;  // the Vulkan call it stands for, as vk::check names it
};
constexpr std::array<PointName, kPoints> kPointNames{{
    {FaultPoint::create_instance, "create_instance", "vkCreateInstance"},
    {FaultPoint::create_device, "create_device", "vkCreateDevice"},
    {FaultPoint::allocate, "allocate", "vkAllocateMemory"},
    {FaultPoint::submit, "submit", "vkQueueSubmit"},
    {FaultPoint::wait, "wait", "vkWaitForFences"},
}};

struct ResultName {
  const char* name;
  VkResult result;
};
constexpr std::array<ResultName, 5> kResultNames{{
    {"device_lost", VK_ERROR_DEVICE_LOST},
    {"out_of_device_memory", VK_ERROR_OUT_OF_DEVICE_MEMORY},
    {"out_of_host_memory", VK_ERROR_OUT_OF_HOST_MEMORY},
    {"initialization_failed", VK_ERROR_INITIALIZATION_FAILED},
    {"incompatible_driver", VK_ERROR_INCOMPATIBLE_DRIVER},
}};

struct Fault {
  bool armed = false;
  VkResult result = VK_SUCCESS;
  int pass = 0;  // calls still to let through
};

// A scorer per thread may be checking calls concurrently: the table is under a mutex, and
// `any_armed` keeps the unarmed path to one atomic load.
struct Faults {
  std::mutex mutex;
  std::array<Fault, kPoints> at;
  std::atomic<bool> any_armed{false};
  std::once_flag env_read;
};

Faults& faults() {
  static Faults f;
  return f;
}

void arm_locked(Faults& f, FaultPoint point, VkResult result, int after) {
  f.at[static_cast<int>(point)] = Fault{true, result, after < 0 ? 0 : after};
  f.any_armed.store(true, std::memory_order_relaxed);
}

Status parse_spec(const std::string& spec, bool apply) {
  std::string_view rest = spec;
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    const std::string_view item = rest.substr(0, comma);
    rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(comma + 1);
    const std::size_t c1 = item.find(':'), c2 = c1 == std::string_view::npos ? c1 : item.find(':', c1 + 1);
    if (c2 == std::string_view::npos)
      return fail(Errc::invalid_argument,
                  fmt::format("LIDARQ_INJECT_FAULT: '{}' is not POINT:RESULT:AFTER", item));
    const std::string_view point = item.substr(0, c1), result = item.substr(c1 + 1, c2 - c1 - 1),
                           after = item.substr(c2 + 1);
    const PointName* p = nullptr;
    for (const auto& n : kPointNames)
      if (point == n.name) p = &n;
    const ResultName* r = nullptr;
    for (const auto& n : kResultNames)
      if (result == n.name) r = &n;
    char* end = nullptr;
    const std::string after_s(after);
    const long n = std::strtol(after_s.c_str(), &end, 10);
    if (!p)
      return fail(Errc::invalid_argument,
                  fmt::format("LIDARQ_INJECT_FAULT: unknown point '{}' (create_instance, "
                              "create_device, allocate, submit, wait)", point));
    if (!r)
      return fail(Errc::invalid_argument,
                  fmt::format("LIDARQ_INJECT_FAULT: unknown result '{}' (device_lost, "
                              "out_of_device_memory, out_of_host_memory, initialization_failed, "
                              "incompatible_driver)", result));
    if (after_s.empty() || *end != '\0' || n < 0 || n > 1'000'000'000)
      return fail(Errc::invalid_argument,
                  fmt::format("LIDARQ_INJECT_FAULT: AFTER '{}' is not a count", after));
    if (apply) {
      Faults& f = faults();
      std::lock_guard lock(f.mutex);
      arm_locked(f, p->point, r->result, static_cast<int>(n));
    }
  }
  return {};
}

}  // namespace

void inject_fault(FaultPoint point, VkResult result, int after_n_calls) {
  Faults& f = faults();
  std::call_once(f.env_read, [] {});  // a test's faults are not overridden by the environment
  std::lock_guard lock(f.mutex);
  arm_locked(f, point, result, after_n_calls);
}

void clear_faults() {
  Faults& f = faults();
  std::call_once(f.env_read, [] {});
  std::lock_guard lock(f.mutex);
  f.at = {};
  f.any_armed.store(false, std::memory_order_relaxed);
}

Status inject_faults_from_spec(const std::string& spec) {
  LIDARQ_TRY(parse_spec(spec, false));  // all or nothing
  return parse_spec(spec, true);
}

VkResult injected_result(VkResult real, const char* call) {
  Faults& f = faults();
  std::call_once(f.env_read, [] {
    // A spec that cannot be read is reported where the user sees it and arms nothing: a test
    // that meant to inject a fault then fails on its missing fault, not on a crash.
    if (const char* spec = std::getenv("LIDARQ_INJECT_FAULT"); spec && *spec)
      if (auto ok = inject_faults_from_spec(spec); !ok)
        std::fprintf(stderr, "lidarq: warning: %s\n", ok.error().message.c_str());
  });
  if (!f.any_armed.load(std::memory_order_relaxed)) return real;
  for (const auto& n : kPointNames) {
    if (std::strcmp(call, n.call) != 0) continue;
    std::lock_guard lock(f.mutex);
    Fault& fault = f.at[static_cast<int>(n.point)];
    if (!fault.armed) return real;
    if (fault.pass > 0) {
      --fault.pass;
      return real;
    }
    return fault.result;
  }
  return real;
}

}  // namespace lidarq::vk
