// The Ouster metadata parser and packet decoder on arbitrary bytes: a 2-byte length, that many
// bytes of metadata JSON, then packets of the size the metadata gives (the rest one short
// packet).
#include <vector>

#include "fuzz_support.hpp"
#include "io/ouster/ouster_meta.hpp"
#include "io/pcap/lidar_stream.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  const size_t meta_len = std::min<size_t>(size - 2, data[0] | data[1] << 8);
  const std::string meta(reinterpret_cast<const char*>(data + 2), meta_len);
  auto parsed = lidarq::ouster::parse_meta(meta);
  if (!parsed) {
    lidarq::fuzz::require_one_line(parsed.error().message);
    return 0;
  }
  auto stream = lidarq::pcap::make_ouster_stream(meta, "meta.json", {}, lidarq::default_frame_setup());
  LIDARQ_FUZZ_REQUIRE(stream.ok());
  const size_t packet = parsed->packet_bytes();
  size_t at = 2 + meta_len;
  // Frames taken as they finish and their buffers given back, as a long capture is read: each
  // later frame decodes into a recycled one.
  auto take_ready = [&] {
    auto& ready = (*stream)->ready;
    while (!ready.empty()) {
      lidarq::fuzz::require_consistent(ready.front().image);
      (*stream)->recycle(std::move(ready.front()));
      ready.pop_front();
    }
  };
  while (at < size) {
    const size_t n = std::min(packet, size - at);
    auto ok = (*stream)->add({data + at, n}, 0.0);
    if (!ok) lidarq::fuzz::require_one_line(ok.error().message);
    at += n;
    take_ready();
  }
  (void)(*stream)->finish();
  take_ready();
  return 0;
}
