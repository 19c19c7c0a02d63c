#pragma once
// decode/<model> benchmarks: captures decoded into frame images (decode.cpp).

namespace lidarq::bench {

/// Registers decode/os-1-128, decode/hdl-32e and decode/vlp-16.
void register_decode_benchmarks();

}  // namespace lidarq::bench
