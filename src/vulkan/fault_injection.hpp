#pragma once
// Fault injection at the library's device boundary, for tests of what happens when a device
// fails: creation refused, a submit or fence wait answering VK_ERROR_DEVICE_LOST mid-run, an
// allocation answering VK_ERROR_OUT_OF_DEVICE_MEMORY. vk::check() passes every VkResult through
// injected_result(), so a fault enters exactly where a real one would and takes the same error
// path (vk_error -> Errc::device_lost / out_of_memory / no_device, with the VkResult).
//
// Armed from a test with inject_fault(), or from outside a process (the CLI, a scan under
// test) with the environment variable, read once at the first Vulkan call:
//   LIDARQ_INJECT_FAULT=POINT:RESULT:AFTER[,POINT:RESULT:AFTER...]
//   POINT  create_instance | create_device | allocate | submit | wait
//   RESULT device_lost | out_of_device_memory | out_of_host_memory | initialization_failed |
//          incompatible_driver
//   AFTER  calls at that point that succeed first; the fault answers every later call
//          (a lost device stays lost), until clear_faults().
// Unarmed, the cost is one relaxed atomic load per checked call.

#include <vulkan/vulkan.h>

#include <optional>
#include <string>

#include "lidarq/result.hpp"

namespace lidarq::vk {

/// Where a fault can enter: the Vulkan call it replaces the result of.
enum class FaultPoint {
  create_instance,  // vkCreateInstance
  create_device,    // vkCreateDevice
  allocate,         // vkAllocateMemory
  submit,           // vkQueueSubmit
  wait,             // vkWaitForFences
};

/// Makes the calls at `point` after the first `after_n_calls` answer `result` (replacing any
/// fault armed there before, and restarting its count).
void inject_fault(FaultPoint point, VkResult result, int after_n_calls = 0);
/// Disarms every fault, those from the environment included.
void clear_faults();
/// Arms faults from a LIDARQ_INJECT_FAULT-style spec; an Error names the part it cannot read.
Status inject_faults_from_spec(const std::string& spec);

/// The result a checked call reports: `real`, or the armed fault at the point `call` names.
VkResult injected_result(VkResult real, const char* call);

}  // namespace lidarq::vk
