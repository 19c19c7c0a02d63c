#pragma once
// A packet capture file as a FrameSource (registered in src/io/frame_source.cpp).

#include <memory>
#include <string>

#include "lidarq/frame_source.hpp"

namespace lidarq::pcap {

/// Opens a .pcap/.pcapng capture of Velodyne or Ouster packets. The Ouster metadata is
/// options.meta, else NAME.json beside the capture, else the .json beside it whose name is the
/// longest prefix of the capture's. Errors name the file.
Result<std::unique_ptr<FrameSource>> open_capture(const std::string& path, const FrameSetup& setup,
                                                  const CaptureOptions& options);

/// The metadata JSON open_capture would use for `path` (empty when there is none).
std::string ouster_meta_for(const std::string& path, const CaptureOptions& options);

}  // namespace lidarq::pcap
