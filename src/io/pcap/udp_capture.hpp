#pragma once
// UDP datagrams out of a packet capture: libpcap reads the container (pcap and pcapng), this
// file peels the link layer, IPv4 and UDP, and puts fragmented datagrams back together
// (libpcap does not; Ouster's 8-25 kB packets are fragmented in most captures).

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::pcap {

/// One UDP datagram, reassembled.
struct UdpDatagram {
  double time = 0.0;  // capture time, seconds since the epoch
  uint32_t src_ip = 0;
  uint32_t dst_ip = 0;
  uint16_t src_port = 0;
  uint16_t dst_port = 0;
  std::vector<uint8_t> payload;
};

/// Reassembles fragmented IPv4 datagrams. Bounded: at most kMaxPending datagrams are in
/// progress (the oldest is dropped beyond that) and none grows past 64 KiB. A datagram's slot
/// and buffers are reused by the next, so a steady stream allocates nothing.
class Ipv4Reassembler {
 public:
  static constexpr std::size_t kMaxPending = 64;
  /// Takes one IPv4 packet (header included). True once its UDP datagram is whole (at once
  /// for an unfragmented one): then `out` holds it, its payload's memory reused. False for a
  /// fragment that completes nothing, a non-UDP packet or a malformed one (`out` unspecified).
  bool add(std::span<const uint8_t> ip, double time, UdpDatagram& out);
  /// Datagrams given up on (their fragments never all came, or too many were in flight).
  uint64_t dropped() const { return dropped_; }

 private:
  using Key = std::tuple<uint32_t, uint32_t, uint16_t, uint8_t>;
  struct Pending {
    bool used = false;                  // a datagram in progress (else a free slot)
    Key key{};
    std::vector<uint8_t> data;          // the IP payload (UDP header included)
    std::vector<std::pair<int, int>> have;  // byte ranges received
    int total = -1;                     // known once the last fragment came
    double first_time = 0.0;
    uint64_t order = 0;
  };
  // The slots (at most kMaxPending), found by key with a linear search: a handful are in use
  // at a time, and freed ones keep their buffers for the next datagram.
  std::vector<Pending> pending_;
  uint64_t next_order_ = 0;
  uint64_t dropped_ = 0;
};

/// Parses one UDP datagram out of an IPv4 payload that is whole (header included) into `out`,
/// reusing its payload's memory: false for a cut or malformed one.
bool parse_udp(std::span<const uint8_t> udp, uint32_t src, uint32_t dst, double time,
               UdpDatagram& out);

/// The IPv4 packet inside a link-layer frame of libpcap link type `linktype` (Ethernet with
/// VLAN tags, Linux cooked v1/v2, raw IP, BSD loopback); empty when it carries no IPv4.
std::span<const uint8_t> ipv4_of_frame(int linktype, std::span<const uint8_t> frame);
/// Why a capture of link type `linktype` gave no IPv4 at all: "no UDP over IPv4" for a link type
/// ipv4_of_frame reads, else that the link type is not read (its number and libpcap's name).
std::string no_ipv4_reason(int linktype);

/// Reads a capture file's UDP datagrams in order.
class UdpCaptureReader {
 public:
  ~UdpCaptureReader();
  UdpCaptureReader(UdpCaptureReader&&) noexcept;
  UdpCaptureReader& operator=(UdpCaptureReader&&) noexcept;
  /// Opens a pcap or pcapng file. A file libpcap cannot read is an error naming it and why.
  static Result<UdpCaptureReader> open(const std::string& path);
  /// The next datagram; nullopt at the end. A truncated or corrupt record is an error (the
  /// reader then stops).
  Result<std::optional<UdpDatagram>> next();
  /// next() without a copy: the reader's own datagram, valid until the next call (nullptr at
  /// the end), its payload's memory reused from one datagram to the next.
  Result<const UdpDatagram*> next_view();
  /// The link type libpcap reports.
  int linktype() const;

 private:
  UdpCaptureReader() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A datagram to write into a test or replay capture.
struct DatagramToWrite {
  double time = 0.0;
  uint16_t dst_port = 0;
  std::vector<uint8_t> payload;
};

/// Writes a classic little-endian pcap (Ethernet, IPv4 127.0.0.1 -> 127.0.0.1, UDP) holding the
/// datagrams, split into IPv4 fragments of at most `mtu` bytes of IP packet when they are
/// larger (0: never). `fragment_order` reversed writes each datagram's fragments last first.
Status write_udp_capture(const std::string& path, const std::vector<DatagramToWrite>& datagrams,
                         int mtu = 0, bool fragments_reversed = false);

}  // namespace lidarq::pcap
