// The Velodyne decoder on arbitrary packets: the input cut into 1206-byte data packets (their
// block flag set, so they get past the first check), the first byte choosing the options; with
// bit 0x40 (and not 0x80) an HDL-64E stream (block 1 a lower block) under a calibration file
// whose every correction is non-zero.
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "lidarq/packet_stream.hpp"

namespace {

// The db.xml of the HDL-64E mode, written once per process.
const std::string& hdl64_calibration() {
  static const std::string path = [] {
    const std::string p = (std::filesystem::temp_directory_path() /
                           ("lidarq_fuzz_db_" + std::to_string(::getpid()) + ".xml"))
                              .string();
    std::ofstream out(p);
    out << "<DB><distLSB_>0.2</distLSB_><points_>";
    for (int l = 0; l < 64; ++l)
      out << "<item><px><id_>" << l << "</id_><rotCorrection_>" << (l % 3 - 1) * 2.5
          << "</rotCorrection_><vertCorrection_>" << -24.0 + 0.4 * l
          << "</vertCorrection_><distCorrection_>120</distCorrection_><distCorrectionX_>126"
             "</distCorrectionX_><distCorrectionY_>117</distCorrectionY_><vertOffsetCorrection_>"
             "20</vertOffsetCorrection_><horizOffsetCorrection_>2.6</horizOffsetCorrection_>"
             "<focalDistance_>1200</focalDistance_><focalSlope_>1.2</focalSlope_></px></item>";
    out << "</points_></DB>";
    return p;
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  lidarq::CaptureOptions options;
  options.return_choice = static_cast<lidarq::ReturnChoice>(data[0] % 3);
  options.cut_azimuth_deg = (data[0] >> 2) * 6.0;
  if (data[0] & 0x80) options.sensor = "vlp16";
  const bool hdl64 = (data[0] & 0xc0) == 0x40;
  if (hdl64) options.calibration = hdl64_calibration();
  auto stream = lidarq::PacketStream::open(options, lidarq::default_frame_setup());
  LIDARQ_FUZZ_REQUIRE(stream.ok());
  std::vector<uint8_t> packet(1206);
  double t = 1e9;
  for (size_t at = 1; at < size; at += 1206) {
    std::fill(packet.begin(), packet.end(), 0);
    std::memcpy(packet.data(), data + at, std::min<size_t>(1206, size - at));
    packet[0] = 0xff;
    packet[1] = 0xee;
    if (hdl64) {
      packet[100] = 0xff;
      packet[101] = 0xdd;
    }
    auto ok = (*stream)->add(packet, t += 5e-4);
    if (!ok) lidarq::fuzz::require_one_line(ok.error().message);
    while (auto f = (*stream)->pop()) lidarq::fuzz::require_consistent(std::get<lidarq::RangeImage>(f->frame));
  }
  (void)(*stream)->flush();
  while (auto f = (*stream)->pop()) lidarq::fuzz::require_consistent(std::get<lidarq::RangeImage>(f->frame));
  return 0;
}
