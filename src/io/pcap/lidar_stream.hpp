#pragma once
// A sensor's UDP packets turned into frames, whatever carries them (a capture file, a live
// socket): the part of a capture reader that knows the vendor.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "lidarq/capture.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_source.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"

namespace lidarq::pcap {

/// What a frame's record says about how whole it is.
struct Completeness {
  uint64_t packets = 0;         // packets that went into the frame
  int64_t columns_expected = 0;  // a full rotation's columns (firings)
  int64_t columns_present = 0;
  uint64_t missing_packets = 0;  // gaps in the packet sequence inside the frame
  uint64_t out_of_order = 0;
  uint64_t duplicate = 0;
  std::string partial;  // "first" / "last": the capture's first or last partial rotation
};

/// One decoded frame before it becomes a SourceFrame.
struct CaptureFrame {
  RangeImage image;
  double timestamp = 0.0;  // sensor time, seconds
  Completeness completeness;
  std::vector<FrameWarning> warnings;
  /// The packets' field read as intensity where the sensor has several (Ouster: "signal" or
  /// "reflectivity"; each has its own scale, so its own gamma-ref); empty where it has one.
  std::string intensity_field;
};

/// The decoded frames waiting to be taken, oldest first, in memory kept from frame to frame (a
/// deque would allocate and free a node for each frame).
class ReadyFrames {
 public:
  bool empty() const { return head_ == frames_.size(); }
  std::size_t size() const { return frames_.size() - head_; }
  CaptureFrame& front() { return frames_[head_]; }
  /// Drops the oldest frame (taken or not).
  void pop_front() {
    if (++head_ == frames_.size()) {
      frames_.clear();
      head_ = 0;
    }
  }
  void push_back(CaptureFrame&& f) {
    // Frames taken from the front make room at the back before the vector would grow.
    if (head_ > 0 && frames_.size() == frames_.capacity()) {
      frames_.erase(frames_.begin(), frames_.begin() + static_cast<std::ptrdiff_t>(head_));
      head_ = 0;
    }
    frames_.push_back(std::move(f));
  }

 private:
  std::vector<CaptureFrame> frames_;
  std::size_t head_ = 0;
};

/// The sensor identity a record carries.
struct SensorIdentity {
  std::string vendor;  // "velodyne", "ouster"
  std::string model;   // "HDL-32E", "OS-1-128", ...
  std::string serial;  // empty when the data does not give it
};

/// A decoder of one sensor's packets.
class LidarStream {
 public:
  virtual ~LidarStream() = default;
  /// Takes one datagram's payload from the sensor's port, received at `time` (seconds since
  /// the epoch). A packet that is not this sensor's is counted and skipped; an error is
  /// something no later packet can fix (an unknown product ID, metadata that does not match).
  virtual Status add(std::span<const uint8_t> payload, double time) = 0;
  /// The input ended: the frame in progress becomes the last (partial) one.
  virtual Status finish() = 0;
  /// The sensor, once known.
  virtual SensorIdentity identity() const = 0;
  /// "velodyne-pcap" / "ouster-pcap".
  virtual std::string kind() const = 0;
  /// Frames ready to take, oldest first.
  ReadyFrames ready;
  /// Datagrams that were not this sensor's packets.
  uint64_t foreign = 0;

  /// Gives back the buffers of a taken frame (its image's arrays, its warnings' vector) for a
  /// later frame: a stream read this way decodes without allocating once they have grown.
  void recycle(CaptureFrame&& spent) { spare_.push_back(std::move(spent)); }

 protected:
  /// A frame to decode into, its image empty under `g`: a recycled one when there is one.
  CaptureFrame new_frame_of(const ImageGeometry& g);

 private:
  std::vector<CaptureFrame> spare_;
};

/// The Velodyne stream (VLP-16, VLP-32C, HDL-32E by product ID and timing).
std::unique_ptr<LidarStream> make_velodyne_stream(const CaptureOptions& options,
                                                  const FrameSetup& setup);
/// True when a datagram looks like a Velodyne data packet (1206 bytes, block flags).
bool looks_like_velodyne(std::span<const uint8_t> payload);

/// The Ouster stream under its metadata JSON text (`meta_name` names it in errors).
Result<std::unique_ptr<LidarStream>> make_ouster_stream(const std::string& meta_json,
                                                        const std::string& meta_name,
                                                        const CaptureOptions& options,
                                                        const FrameSetup& setup);
/// The Ouster metadata's lidar UDP port (7502 when it does not say).
int ouster_meta_port(const std::string& meta_json);

/// A decoded frame into `out`, with its record fields and warnings: the frame's image and
/// warnings swapped in, so that `frame` leaves holding out's old buffers (for
/// LidarStream::recycle), and the record fields written into out's string.
void take_source_frame(CaptureFrame& frame, int64_t index, const SensorIdentity& sensor,
                       SourceFrame& out);

inline constexpr int kVelodyneDataPort = 2368;
inline constexpr int kOusterLidarPort = 7502;

}  // namespace lidarq::pcap
