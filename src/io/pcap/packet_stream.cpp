// The live stream: a LidarStream without a file around it.

#include "lidarq/packet_stream.hpp"

#include <fstream>
#include <sstream>

#include "io/pcap/lidar_stream.hpp"

namespace lidarq {

Result<std::unique_ptr<PacketStream>> PacketStream::open(const CaptureOptions& options,
                                                         const FrameSetup& setup) {
  std::unique_ptr<PacketStream> s(new PacketStream());
  if (!options.meta.empty()) {
    std::ifstream in(options.meta, std::ios::binary);
    if (!in) return fail(Errc::io, "cannot open the Ouster metadata").with_context(options.meta);
    std::ostringstream text;
    text << in.rdbuf();
    auto stream = pcap::make_ouster_stream(text.str(), options.meta, options, setup);
    if (!stream) return stream.error();
    s->stream_ = std::move(stream).value();
    s->default_port_ = pcap::ouster_meta_port(text.str());
  } else {
    s->stream_ = pcap::make_velodyne_stream(options, setup);
    s->default_port_ = pcap::kVelodyneDataPort;
  }
  return s;
}

PacketStream::~PacketStream() = default;

Status PacketStream::add(std::span<const uint8_t> payload, double time) {
  auto ok = stream_->add(payload, time);
  while (stream_->ready.size() > kMaxReady) {
    stream_->recycle(std::move(stream_->ready.front()));  // dropped, its buffers kept
    stream_->ready.pop_front();
    ++next_index_;  // the index stays the frame's position in the stream
  }
  return ok;
}

Status PacketStream::flush() { return stream_->finish(); }

std::optional<SourceFrame> PacketStream::pop() {
  SourceFrame f;
  if (!pop_into(f)) return std::nullopt;
  return f;
}

bool PacketStream::pop_into(SourceFrame& frame) {
  if (stream_->ready.empty()) return false;
  pcap::CaptureFrame& f = stream_->ready.front();
  pcap::take_source_frame(f, next_index_++, stream_->identity(), frame);
  stream_->recycle(std::move(f));
  stream_->ready.pop_front();
  return true;
}

uint64_t PacketStream::foreign() const { return stream_->foreign; }

}  // namespace lidarq
