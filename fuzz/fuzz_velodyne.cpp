// The Velodyne decoder on arbitrary packets: the input cut into 1206-byte data packets (their
// block flag set, so they get past the first check), the first byte choosing the options.
#include <cstring>
#include <vector>

#include "fuzz_support.hpp"
#include "lidarq/packet_stream.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  lidarq::CaptureOptions options;
  options.return_choice = static_cast<lidarq::ReturnChoice>(data[0] % 3);
  options.cut_azimuth_deg = (data[0] >> 2) * 6.0;
  if (data[0] & 0x80) options.sensor = "vlp16";
  auto stream = lidarq::PacketStream::open(options, lidarq::default_frame_setup());
  LIDARQ_FUZZ_REQUIRE(stream.ok());
  std::vector<uint8_t> packet(1206);
  double t = 1e9;
  for (size_t at = 1; at < size; at += 1206) {
    std::fill(packet.begin(), packet.end(), 0);
    std::memcpy(packet.data(), data + at, std::min<size_t>(1206, size - at));
    packet[0] = 0xff;
    packet[1] = 0xee;
    auto ok = (*stream)->add(packet, t += 5e-4);
    if (!ok) lidarq::fuzz::require_one_line(ok.error().message);
    while (auto f = (*stream)->pop()) lidarq::fuzz::require_consistent(std::get<lidarq::RangeImage>(f->frame));
  }
  (void)(*stream)->flush();
  while (auto f = (*stream)->pop()) lidarq::fuzz::require_consistent(std::get<lidarq::RangeImage>(f->frame));
  return 0;
}
