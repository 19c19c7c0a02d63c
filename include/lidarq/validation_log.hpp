#pragma once
// Vulkan validation-layer messages collected for a test or a tool to inspect. Shared by the
// caller and the Vulkan instance, so it outlives device and instance teardown and catches the
// messages they produce.

#include <mutex>
#include <string>
#include <vector>

namespace lidarq {

class ValidationLog {
 public:
  /// Records one message (called from the debug-utils callback, any thread).
  void add(std::string message) {
    std::lock_guard lock(mutex_);
    messages_.push_back(std::move(message));
  }
  /// A copy of everything recorded so far.
  std::vector<std::string> messages() const {
    std::lock_guard lock(mutex_);
    return messages_;
  }
  std::size_t count() const {
    std::lock_guard lock(mutex_);
    return messages_.size();
  }

 private:
  mutable std::mutex mutex_;
  std::vector<std::string> messages_;
};

}  // namespace lidarq
