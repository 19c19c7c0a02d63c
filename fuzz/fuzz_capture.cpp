// A packet capture on arbitrary bytes: libpcap's pcap/pcapng container, link layers, IPv4
// fragment reassembly and UDP, then the Velodyne decoder on port 2368, frame by frame into one
// recycled frame.
#include "fuzz_support.hpp"
#include "io/pcap/capture_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto source = lidarq::pcap::open_capture(lidarq::fuzz::as_file(data, size),
                                           lidarq::default_frame_setup(), {});
  if (!source) {
    lidarq::fuzz::require_one_line(source.error().message);
    return 0;
  }
  // Into one frame, as a long capture is read: each decodes into the buffers the last left.
  lidarq::SourceFrame frame;
  while (true) {
    auto got = (*source)->next_into(frame);
    if (got && !*got) break;
    if (got) lidarq::fuzz::require_consistent(std::get<lidarq::RangeImage>(frame.frame));
    else lidarq::fuzz::require_one_line(got.error().message);
  }
  return 0;
}
