#pragma once
// Vendor packet captures (Velodyne, Ouster; pcap and pcapng through libpcap) and the live UDP
// stream of a sensor: decoded into each frame's native range image.

#include <string>

namespace lidarq {

/// How packet captures are read (CLI: --port, --meta, --calibration, ...).
struct CaptureOptions {
  int port = 0;              // UDP destination port; 0: the vendors' defaults
  std::string meta;          // Ouster metadata JSON; empty: NAME.json beside the capture
  std::string calibration;   // Velodyne HDL-64E calibration db.xml
};

}  // namespace lidarq
