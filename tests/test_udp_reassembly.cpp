// The IPv4 reassembler of the capture reader (src/io/pcap/udp_capture.*): fragments in any
// order give the datagram, more datagrams in progress than it holds drop the oldest, and a
// steady stream of fragmented datagrams allocates nothing once its slots are warm.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "bench/alloc_counter.hpp"
#include "io/pcap/udp_capture.hpp"

namespace lidarq::pcap {
namespace {

// The UDP datagram (header and payload) of `payload` from port 7502 to 7502.
std::vector<uint8_t> udp_of(const std::vector<uint8_t>& payload) {
  const auto length = static_cast<uint16_t>(8 + payload.size());
  std::vector<uint8_t> u(length, 0);
  u[0] = u[2] = 0x1d;
  u[1] = u[3] = 0x4e;
  u[4] = static_cast<uint8_t>(length >> 8);
  u[5] = static_cast<uint8_t>(length);
  std::copy(payload.begin(), payload.end(), u.begin() + 8);
  return u;
}

// The IPv4 fragments of `udp` (datagram id `id`), `step` bytes of it each (a multiple of 8).
std::vector<std::vector<uint8_t>> fragments(const std::vector<uint8_t>& udp, uint16_t id,
                                            std::size_t step) {
  std::vector<std::vector<uint8_t>> out;
  for (std::size_t at = 0; at < udp.size(); at += step) {
    const std::size_t n = std::min(step, udp.size() - at);
    const bool more = at + n < udp.size();
    const auto total = static_cast<uint16_t>(20 + n);
    const auto flags = static_cast<uint16_t>((more ? 0x2000 : 0) | (at / 8));
    const uint8_t header[20] = {0x45, 0, static_cast<uint8_t>(total >> 8), static_cast<uint8_t>(total),
                                static_cast<uint8_t>(id >> 8), static_cast<uint8_t>(id),
                                static_cast<uint8_t>(flags >> 8), static_cast<uint8_t>(flags),
                                64, 17, 0, 0, 127, 0, 0, 1, 127, 0, 0, 1};
    std::vector<uint8_t> p(20 + n);
    std::copy(header, header + 20, p.begin());
    std::copy(udp.begin() + static_cast<std::ptrdiff_t>(at),
              udp.begin() + static_cast<std::ptrdiff_t>(at + n), p.begin() + 20);
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<uint8_t> payload_of(std::size_t n, int seed) {
  std::vector<uint8_t> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<uint8_t>(i * 7 + static_cast<std::size_t>(seed));
  return p;
}

TEST(UdpReassembly, FragmentsInAnyOrderGiveTheDatagram) {
  const auto payload = payload_of(3000, 1);
  auto parts = fragments(udp_of(payload), 77, 1480);
  ASSERT_EQ(parts.size(), 3u);
  for (int order = 0; order < 2; ++order) {
    if (order == 1) std::reverse(parts.begin(), parts.end());
    Ipv4Reassembler r;
    UdpDatagram out;
    for (std::size_t k = 0; k < parts.size(); ++k) {
      const bool whole = r.add(parts[k], 1.5, out);
      ASSERT_EQ(whole, k + 1 == parts.size()) << "fragment " << k << ", order " << order;
    }
    EXPECT_EQ(out.payload, payload);
    EXPECT_EQ(out.dst_port, 7502);
    EXPECT_EQ(out.src_ip, 0x7f000001u);
    EXPECT_EQ(r.dropped(), 0u);
  }
}

TEST(UdpReassembly, DuplicatesOverlapsAndReusedSlotsGiveEachDatagramItsOwnBytes) {
  Ipv4Reassembler r;
  UdpDatagram out;
  // A fragment repeated, and one overlapping its neighbour (fragments of 1480 and of 1000
  // bytes of the same datagram): still the datagram, once.
  const auto big = payload_of(4000, 3);
  const auto coarse = fragments(udp_of(big), 9, 1480);
  const auto fine = fragments(udp_of(big), 9, 1000);
  EXPECT_FALSE(r.add(coarse[0], 0.0, out));
  EXPECT_FALSE(r.add(coarse[0], 0.0, out));
  EXPECT_FALSE(r.add(fine[1], 0.0, out));  // bytes 1000..2000, inside and past coarse[0]
  EXPECT_FALSE(r.add(coarse[1], 0.0, out));
  ASSERT_TRUE(r.add(coarse[2], 0.0, out));
  EXPECT_EQ(out.payload, big);
  // The same id again after it completed: a new datagram, here a short one in the slot the
  // long one used (its buffer longer than the new datagram): only its own bytes.
  const auto small = payload_of(1600, 4);
  const auto parts = fragments(udp_of(small), 9, 1480);
  EXPECT_FALSE(r.add(parts[1], 0.0, out));
  ASSERT_TRUE(r.add(parts[0], 0.0, out));
  EXPECT_EQ(out.payload, small);
  EXPECT_EQ(r.dropped(), 0u);
}

TEST(UdpReassembly, MoreDatagramsInProgressThanSlotsDropTheOldest) {
  Ipv4Reassembler r;
  UdpDatagram out;
  std::vector<std::vector<std::vector<uint8_t>>> datagrams;
  for (std::size_t d = 0; d <= Ipv4Reassembler::kMaxPending; ++d)
    datagrams.push_back(fragments(udp_of(payload_of(2000, static_cast<int>(d))),
                                  static_cast<uint16_t>(d), 1480));
  for (auto& f : datagrams) EXPECT_FALSE(r.add(f[0], 0.0, out));  // first halves
  EXPECT_EQ(r.dropped(), 1u) << "one more than the slots";
  // The others are whole with their second halves; the oldest, datagram 0, was the one given
  // up: its second half alone completes nothing.
  for (std::size_t d = 1; d < datagrams.size(); ++d) {
    ASSERT_TRUE(r.add(datagrams[d][1], 0.0, out)) << "datagram " << d;
    EXPECT_EQ(out.payload, payload_of(2000, static_cast<int>(d)));
  }
  EXPECT_FALSE(r.add(datagrams[0][1], 0.0, out));
  EXPECT_EQ(r.dropped(), 1u);
}

TEST(UdpReassembly, AStreamOfFragmentedDatagramsAllocatesNothingOnceWarm) {
  Ipv4Reassembler r;
  UdpDatagram out;
  std::vector<std::vector<std::vector<uint8_t>>> datagrams;
  for (int d = 0; d < 300; ++d)
    datagrams.push_back(fragments(udp_of(payload_of(8000 + static_cast<std::size_t>(d % 5) * 10, d)),
                                  static_cast<uint16_t>(d), 1480));
  uint64_t before = 0;
  std::size_t whole = 0, right = 0;
  for (std::size_t d = 0; d < datagrams.size(); ++d) {
    if (d == 20) before = bench::allocation_count();
    auto& f = datagrams[d];
    for (std::size_t k = 0; k < f.size(); ++k) {
      if (!r.add(f[k], 0.0, out)) continue;
      ++whole;
      // Compared without a copy: the payload of datagram d.
      const std::size_t n = 8000 + (d % 5) * 10;
      bool same = out.payload.size() == n;
      for (std::size_t i = 0; same && i < n; ++i)
        same = out.payload[i] == static_cast<uint8_t>(i * 7 + d);
      right += same;
    }
  }
  EXPECT_EQ(whole, datagrams.size());
  EXPECT_EQ(right, datagrams.size());
  EXPECT_EQ(bench::allocation_count() - before, 0u) << "allocations after the first 20 datagrams";
}

}  // namespace
}  // namespace lidarq::pcap
