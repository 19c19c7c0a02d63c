// decode/<model>: a capture file decoded into frame images on one core (libpcap, IPv4
// reassembly, the vendor's decoder), in frames per CPU second (the decoder is one thread, so
// CPU time is what one core needs, whatever else the machine runs) and as a multiple of the
// sensor's 10 Hz. The Ouster case reads the real OS-1-128 capture; the Velodyne ones read captures
// of ten full rotations built from the manual's packet layout (the real HDL-32E capture holds
// less than one).

#include "decode.hpp"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "data_dir.hpp"
#include "io/pcap/capture_source.hpp"
#include "io/pcap/udp_capture.hpp"

namespace lidarq::bench {

namespace {

// `rotations` rotations of a model at 600 rpm: `lasers` per firing, `firings` per block,
// `block_us` per block, `step` hundredths of a degree per block.
std::string velodyne_capture(const std::string& name, int lasers, int firings, double block_us,
                             int step, uint8_t id, int rotations) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("lidarq_bench_" + name + ".pcap")).string();
  std::vector<pcap::DatagramToWrite> packets;
  const int per_rotation = 36000 / (step * 12);
  for (int k = 0; k < rotations * per_rotation; ++k) {
    std::vector<uint8_t> p(1206, 0);
    for (int b = 0; b < 12; ++b) {
      const int az = ((k * 12 + b) * step) % 36000;
      p[b * 100] = 0xff;
      p[b * 100 + 1] = 0xee;
      p[b * 100 + 2] = static_cast<uint8_t>(az);
      p[b * 100 + 3] = static_cast<uint8_t>(az >> 8);
      for (int c = 0; c < lasers * firings; ++c) {
        const int d = 2000 + (c * 37 + k * 11 + b) % 20000;
        p[b * 100 + 4 + 3 * c] = static_cast<uint8_t>(d);
        p[b * 100 + 5 + 3 * c] = static_cast<uint8_t>(d >> 8);
        p[b * 100 + 6 + 3 * c] = static_cast<uint8_t>(c + k);
      }
    }
    const auto stamp = static_cast<uint32_t>(k * 12 * block_us);
    std::memcpy(p.data() + 1200, &stamp, 4);
    p[1204] = 0x37;
    p[1205] = id;
    packets.push_back({1.7e9 + stamp * 1e-6, 2368, std::move(p)});
  }
  if (auto ok = pcap::write_udp_capture(path, packets); !ok)
    fmt::print(stderr, "lidarq_bench: {}\n", ok.error().message);
  return path;
}

void run_decode(benchmark::State& state, const std::string& path, const CaptureOptions& options) {
  int64_t frames = 0;
  for (auto _ : state) {
    auto source = pcap::open_capture(path, default_frame_setup(), options);
    if (!source) {
      state.SkipWithError(source.error().message.c_str());
      return;
    }
    while (auto f = (*source)->next()) {
      if (!*f) {
        state.SkipWithError(f->error().message.c_str());
        return;
      }
      benchmark::DoNotOptimize(std::get<RangeImage>((**f).frame).range.data());
      ++frames;
    }
  }
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames),
                                                      benchmark::Counter::kIsRate);
  // The sensors turn at 10 Hz: frames per second / 10 is how many times real time.
  state.counters["x_realtime"] = benchmark::Counter(static_cast<double>(frames) / 10.0,
                                                    benchmark::Counter::kIsRate);
}

}  // namespace

void register_decode_benchmarks() {
  const std::string ouster = data_dir() + "/ouster_pcaps/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  if (std::filesystem::exists(ouster)) {
    benchmark::RegisterBenchmark("decode/os-1-128",
                                 [ouster](benchmark::State& st) { run_decode(st, ouster, {}); })
        ->Unit(benchmark::kMillisecond);
  }
  const std::string hdl32 = velodyne_capture("hdl32e", 32, 1, 46.08, 17, 0x21, 10);
  benchmark::RegisterBenchmark("decode/hdl-32e",
                               [hdl32](benchmark::State& st) { run_decode(st, hdl32, {}); })
      ->Unit(benchmark::kMillisecond);
  const std::string vlp16 = velodyne_capture("vlp16", 16, 2, 110.592, 40, 0x22, 10);
  benchmark::RegisterBenchmark("decode/vlp-16",
                               [vlp16](benchmark::State& st) { run_decode(st, vlp16, {}); })
      ->Unit(benchmark::kMillisecond);
}

}  // namespace lidarq::bench
