// The Vulkan instance (with the validation layer and its messenger when asked), the
// description of physical devices, and list_devices().

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "lidarq/validation_log.hpp"
#include "vulkan/handles.hpp"

namespace lidarq::vk {
namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

VKAPI_ATTR VkBool32 VKAPI_CALL record_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data,
                                              void* user) {
  const char* level = severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT ? "error" : "warning";
  static_cast<ValidationLog*>(user)->add(
      fmt::format("{}: {}", level, data && data->pMessage ? data->pMessage : "(no message)"));
  return VK_FALSE;
}

bool layer_has_extension(const char* layer, const char* extension) {
  uint32_t count = 0;
  if (vkEnumerateInstanceExtensionProperties(layer, &count, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> all(count);
  if (vkEnumerateInstanceExtensionProperties(layer, &count, all.data()) != VK_SUCCESS) return false;
  for (const auto& e : all)
    if (std::strcmp(e.extensionName, extension) == 0) return true;
  return false;
}

bool has_layer(const char* name) {
  uint32_t count = 0;
  if (vkEnumerateInstanceLayerProperties(&count, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> layers(count);
  if (vkEnumerateInstanceLayerProperties(&count, layers.data()) != VK_SUCCESS) return false;
  for (const auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

}  // namespace

Result<Instance> Instance::create(std::shared_ptr<ValidationLog> log) {
  uint32_t loader_version = VK_API_VERSION_1_1;
  if (vkEnumerateInstanceVersion(&loader_version) != VK_SUCCESS) loader_version = VK_API_VERSION_1_0;
  if (loader_version < VK_API_VERSION_1_1)
    return fail(Errc::no_device, "the Vulkan loader is older than 1.1");

  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "lidarq";
  app.pEngineName = "lidarq";
  // 1.2 lets describe() read the driver's name; devices report their own version anyway.
  app.apiVersion = loader_version >= VK_API_VERSION_1_2 ? VK_API_VERSION_1_2 : VK_API_VERSION_1_1;

  std::vector<const char*> layers, extensions;
  VkDebugUtilsMessengerCreateInfoEXT messenger_info{};
  messenger_info.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
  messenger_info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                                   VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messenger_info.pfnUserCallback = record_message;
  messenger_info.pUserData = log.get();

  const VkValidationFeatureEnableEXT enables[] = {
      VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  VkValidationFeaturesEXT validation_features{};
  validation_features.sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT;
  validation_features.enabledValidationFeatureCount = 1;
  validation_features.pEnabledValidationFeatures = enables;

  VkInstanceCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  info.pApplicationInfo = &app;
  if (log) {
    if (!has_layer(kValidationLayer))
      return fail(Errc::unsupported,
                  fmt::format("validation requested but {} is not installed", kValidationLayer));
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    // Chained so vkCreateInstance and vkDestroyInstance report into the log too.
    info.pNext = &messenger_info;
    // Synchronization validation as well: a missing barrier between passes, or between the
    // two submissions in flight, is a message like any other. LIDARQ_SYNC_VALIDATION=0 turns
    // it off: the layer's syncval leaks memory that LeakSanitizer reports after the layer is
    // unloaded (tools/sanitize.sh sets it; the plain suite keeps it on).
    const char* sync = std::getenv("LIDARQ_SYNC_VALIDATION");
    const bool want_sync = !(sync && std::strcmp(sync, "0") == 0);
    if (want_sync &&
        layer_has_extension(kValidationLayer, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME)) {
      extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
      validation_features.pNext = info.pNext;
      info.pNext = &validation_features;
    }
  }
  info.enabledLayerCount = static_cast<uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();

  Instance instance;
  instance.log_ = std::move(log);
  LIDARQ_TRY(check(vkCreateInstance(&info, nullptr, &instance.instance_), "vkCreateInstance"));
  if (instance.log_) {
    auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance.instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create_messenger)
      return fail(Errc::unsupported, "vkCreateDebugUtilsMessengerEXT is not available");
    LIDARQ_TRY(check(create_messenger(instance.instance_, &messenger_info, nullptr,
                                      &instance.messenger_),
                     "vkCreateDebugUtilsMessengerEXT"));
  }
  return instance;
}

Instance::Instance(Instance&& o) noexcept
    : instance_(std::exchange(o.instance_, VK_NULL_HANDLE)),
      messenger_(std::exchange(o.messenger_, VK_NULL_HANDLE)),
      log_(std::move(o.log_)) {}

Instance& Instance::operator=(Instance&& o) noexcept {
  if (this != &o) {
    reset();
    instance_ = std::exchange(o.instance_, VK_NULL_HANDLE);
    messenger_ = std::exchange(o.messenger_, VK_NULL_HANDLE);
    log_ = std::move(o.log_);
  }
  return *this;
}

Instance::~Instance() { reset(); }

void Instance::reset() {
  if (instance_ == VK_NULL_HANDLE) return;
  if (messenger_ != VK_NULL_HANDLE) {
    auto destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy_messenger) destroy_messenger(instance_, messenger_, nullptr);
    messenger_ = VK_NULL_HANDLE;
  }
  vkDestroyInstance(instance_, nullptr);  // still reports through the chained messenger
  instance_ = VK_NULL_HANDLE;
  log_.reset();  // only now may the log go
}

Result<std::vector<VkPhysicalDevice>> Instance::physical_devices() const {
  uint32_t count = 0;
  LIDARQ_TRY(check(vkEnumeratePhysicalDevices(instance_, &count, nullptr),
                   "vkEnumeratePhysicalDevices"));
  std::vector<VkPhysicalDevice> devices(count);
  VkResult r = vkEnumeratePhysicalDevices(instance_, &count, devices.data());
  if (r != VK_SUCCESS && r != VK_INCOMPLETE) return vk_error(r, "vkEnumeratePhysicalDevices");
  devices.resize(count);
  return devices;
}

namespace {

DeviceType device_type(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return DeviceType::integrated_gpu;
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return DeviceType::discrete_gpu;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return DeviceType::virtual_gpu;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return DeviceType::cpu;
    default: return DeviceType::other;
  }
}

}  // namespace

DeviceInfo describe(VkPhysicalDevice physical, int index) {
  VkPhysicalDeviceProperties base{};
  vkGetPhysicalDeviceProperties(physical, &base);

  VkPhysicalDeviceSubgroupProperties subgroup{};
  subgroup.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES;
  VkPhysicalDeviceDriverProperties driver{};
  driver.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES;
  VkPhysicalDeviceProperties2 props{};
  props.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
  const bool v11 = base.apiVersion >= VK_API_VERSION_1_1;
  if (v11) {
    props.pNext = &subgroup;
    if (base.apiVersion >= VK_API_VERSION_1_2) subgroup.pNext = &driver;
    vkGetPhysicalDeviceProperties2(physical, &props);
  }
  VkPhysicalDeviceFeatures features{};
  vkGetPhysicalDeviceFeatures(physical, &features);

  DeviceInfo d;
  d.index = index;
  d.name = base.deviceName;
  d.type = device_type(base.deviceType);
  d.api_version = base.apiVersion;
  d.vendor_id = base.vendorID;
  d.device_id = base.deviceID;
  if (base.apiVersion >= VK_API_VERSION_1_2) {
    d.driver_name = driver.driverName;
    d.driver_info = driver.driverInfo;
  }
  if (v11) {
    d.subgroup_size = subgroup.subgroupSize;
    d.subgroup_operations = subgroup.supportedOperations;
    d.subgroup_stages = subgroup.supportedStages;
  }
  const VkPhysicalDeviceLimits& l = base.limits;
  d.max_shared_memory = l.maxComputeSharedMemorySize;
  d.max_workgroup_invocations = l.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) {
    d.max_workgroup_size[i] = l.maxComputeWorkGroupSize[i];
    d.max_workgroup_count[i] = l.maxComputeWorkGroupCount[i];
  }
  d.max_storage_buffer_range = l.maxStorageBufferRange;
  d.max_texel_buffer_elements = l.maxTexelBufferElements;
  d.float_texel_buffers = true;
  for (VkFormat f : {VK_FORMAT_R32_SFLOAT, VK_FORMAT_R32G32B32A32_SFLOAT}) {
    VkFormatProperties p{};
    vkGetPhysicalDeviceFormatProperties(physical, f, &p);
    d.float_texel_buffers =
        d.float_texel_buffers && (p.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT);
  }
  d.shader_float64 = features.shaderFloat64 == VK_TRUE;
  d.timestamp_period = l.timestampPeriod;

  if (const auto compute = find_compute_queue(physical)) {
    d.has_compute_queue = true;
    d.timestamps = compute->timestamp_bits > 0 && l.timestampPeriod > 0.0f;
  }
  return d;
}

}  // namespace lidarq::vk

namespace lidarq {

Result<std::vector<DeviceInfo>> list_devices() {
  auto instance = vk::Instance::create(nullptr);
  if (!instance) return instance.error();
  auto physical = instance->physical_devices();
  if (!physical) return physical.error();
  std::vector<DeviceInfo> out;
  for (std::size_t i = 0; i < physical->size(); ++i)
    out.push_back(vk::describe((*physical)[i], static_cast<int>(i)));
  return out;
}

}  // namespace lidarq
