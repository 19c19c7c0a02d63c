#pragma once
// A warning about an input: its own header so that frame_setup.hpp (the input checks of a
// frame) and frame_source.hpp (what a container reports) share it.

#include <string>

namespace lidarq {

/// Something wrong with an input that did not stop it being scored. Records list them as
/// "warnings": [{"kind", "message"}]; the CLI prints one stderr line per kind per run.
struct FrameWarning {
  std::string kind;     // snake_case, stable: "partial_rotation", "missing_packets", ...
  std::string message;  // one line, for people
  bool operator==(const FrameWarning&) const = default;
};

}  // namespace lidarq
