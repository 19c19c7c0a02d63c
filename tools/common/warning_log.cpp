#include "warning_log.hpp"

#include <iostream>

#include "lidarq/quote_bytes.hpp"

namespace lidarq::cli {

void WarningLog::note(const std::string& source, const std::vector<FrameWarning>& warnings) {
  std::lock_guard lock(mutex_);
  for (const FrameWarning& w : warnings) {
    if (!printed_.insert(w.kind).second) continue;
    std::cerr << program_ << ": " << quote_bytes(source) << ": warning: " << w.message << " ["
              << w.kind << "; once per run]\n";
  }
}

}  // namespace lidarq::cli
