#include "lidarq/result.hpp"

namespace lidarq {

const char* errc_name(Errc code) {
  switch (code) {
    case Errc::invalid_argument: return "invalid_argument";
    case Errc::io: return "io";
    case Errc::parse: return "parse";
    case Errc::unsupported: return "unsupported";
    case Errc::no_device: return "no_device";
    case Errc::vulkan: return "vulkan";
    case Errc::device_lost: return "device_lost";
    case Errc::out_of_memory: return "out_of_memory";
    case Errc::internal: return "internal";
  }
  return "unknown";
}

}  // namespace lidarq
