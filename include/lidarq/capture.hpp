#pragma once
// Vendor packet captures (Velodyne, Ouster; pcap and pcapng through libpcap) and the live UDP
// stream of a sensor: decoded into each frame's native range image.

#include <optional>
#include <string>

namespace lidarq {

/// Which return of a dual-return Velodyne stream a pixel keeps (--return).
enum class ReturnChoice { strongest, last, nearest };
/// Parses a --return value; nullopt for an unknown name.
std::optional<ReturnChoice> parse_return_choice(const std::string& s);

/// How packet captures are read (CLI: --port, --meta, --calibration, ...).
struct CaptureOptions {
  int port = 0;              // UDP destination port; 0: the vendors' defaults
  std::string meta;          // Ouster metadata JSON; empty: NAME.json beside the capture
  std::string calibration;   // Velodyne HDL-64E calibration db.xml
  /// The Velodyne model when --sensor names one ("vlp16", "hdl32", "vlp32c"): it decides over
  /// the product-ID byte and the timing. Empty: autodetect.
  std::string sensor;
  ReturnChoice return_choice = ReturnChoice::strongest;  // dual-return streams
  double cut_azimuth_deg = 0.0;  // Velodyne: where a rotation is cut into frames (--cut-azimuth)
  /// Ouster's intensity: "signal" or "reflectivity" (--intensity-field, the setup's
  /// intensity_field); empty: signal where the profile has it, else reflectivity.
  std::string intensity_field;
};

}  // namespace lidarq
