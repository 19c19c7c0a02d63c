#pragma once
// A live sensor's UDP stream decoded into frames: the capture decoders (Velodyne, Ouster)
// fed one datagram at a time, for `lidarq monitor --udp`. Memory is bounded whatever arrives:
// one frame in progress, and the frames finished but not yet taken.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "lidarq/capture.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_source.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

namespace pcap {
class LidarStream;
}

class PacketStream {
 public:
  /// Ouster when options.meta names its metadata JSON, else Velodyne (the model autodetected,
  /// or --sensor's). Errors name the metadata file.
  static Result<std::unique_ptr<PacketStream>> open(const CaptureOptions& options,
                                                    const FrameSetup& setup);
  ~PacketStream();
  PacketStream(const PacketStream&) = delete;
  PacketStream& operator=(const PacketStream&) = delete;

  /// One datagram's payload, received at `time` (seconds since the epoch). A datagram that is
  /// not the sensor's is counted and skipped; an error is one no later datagram can fix
  /// (an unknown product ID, metadata that does not match), and the stream goes on.
  Status add(std::span<const uint8_t> payload, double time);
  /// The sensor fell silent (or the input ended): the frame in progress is finished as it is.
  Status flush();
  /// The oldest finished frame, numbered from 0 in arrival order.
  std::optional<SourceFrame> pop();
  /// pop() into `frame`, false when none is finished: the stream keeps frame's old buffers
  /// for a later frame (FrameSource::next_into), so a steady stream allocates nothing.
  bool pop_into(SourceFrame& frame);
  /// The UDP port the vendor sends to (Velodyne 2368; Ouster the metadata's udp_port_lidar).
  int default_port() const { return default_port_; }
  /// Datagrams that were not the sensor's packets.
  uint64_t foreign() const;

 private:
  PacketStream() = default;
  /// Frames the decoder may hold finished before pop() takes them; older ones are dropped.
  static constexpr std::size_t kMaxReady = 8;
  std::unique_ptr<pcap::LidarStream> stream_;
  int default_port_ = 0;
  int64_t next_index_ = 0;
};

}  // namespace lidarq
