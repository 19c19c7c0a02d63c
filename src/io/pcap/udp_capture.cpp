// Link layer, IPv4 (with fragment reassembly) and UDP, out of libpcap's records.

#include "io/pcap/udp_capture.hpp"

#include <pcap/pcap.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include <fmt/format.h>

namespace lidarq::pcap {

namespace {

uint16_t be16(const uint8_t* p) { return static_cast<uint16_t>(p[0] << 8 | p[1]); }
uint32_t be32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) << 24 | static_cast<uint32_t>(p[1]) << 16 |
         static_cast<uint32_t>(p[2]) << 8 | p[3];
}

constexpr uint16_t kEtherIpv4 = 0x0800;
constexpr uint16_t kEtherVlan = 0x8100;
constexpr uint16_t kEtherQinQ = 0x88a8;
constexpr uint8_t kProtoUdp = 17;
constexpr std::size_t kMaxDatagram = 65535;

// Ethernet-style type field at `offset`, then VLAN tags: the IPv4 payload or empty.
std::span<const uint8_t> after_ethertype(std::span<const uint8_t> f, std::size_t offset) {
  while (offset + 2 <= f.size()) {
    const uint16_t type = be16(f.data() + offset);
    if (type == kEtherIpv4) return f.subspan(offset + 2);
    if (type != kEtherVlan && type != kEtherQinQ) return {};
    offset += 4;  // the tag's TCI, then the inner type
  }
  return {};
}

}  // namespace

std::span<const uint8_t> ipv4_of_frame(int linktype, std::span<const uint8_t> f) {
  switch (linktype) {
    case DLT_EN10MB:
      return after_ethertype(f, 12);
    case DLT_LINUX_SLL:  // 16-byte cooked header, protocol at 14
      return after_ethertype(f, 14);
    case DLT_LINUX_SLL2:  // 20-byte header, protocol at 0
      if (f.size() < 20 || be16(f.data()) != kEtherIpv4) return {};
      return f.subspan(20);
    case DLT_RAW:
    case DLT_IPV4:
      return f;
    case DLT_NULL:  // 4-byte address family in host order: 2 is AF_INET
      if (f.size() < 4 || (f[0] != 2 && f[3] != 2)) return {};
      return f.subspan(4);
    default:
      return {};
  }
}

std::string no_ipv4_reason(int linktype) {
  switch (linktype) {
    case DLT_EN10MB:
    case DLT_LINUX_SLL:
    case DLT_LINUX_SLL2:
    case DLT_RAW:
    case DLT_IPV4:
    case DLT_NULL:
      return "no UDP over IPv4";
    default: {
      const char* name = pcap_datalink_val_to_name(linktype);
      return fmt::format("link type {}{} is not read: Ethernet, Linux cooked, raw IPv4 and BSD "
                         "loopback are",
                         linktype, name ? fmt::format(" ({})", name) : std::string());
    }
  }
}

bool parse_udp(std::span<const uint8_t> udp, uint32_t src, uint32_t dst, double time,
               UdpDatagram& d) {
  if (udp.size() < 8) return false;
  const std::size_t length = be16(udp.data() + 4);
  // The UDP length field bounds the payload (Ethernet pads short frames); a length past the
  // data is a cut datagram.
  if (length < 8 || length > udp.size()) return false;
  d.time = time;
  d.src_ip = src;
  d.dst_ip = dst;
  d.src_port = be16(udp.data());
  d.dst_port = be16(udp.data() + 2);
  d.payload.assign(udp.begin() + 8, udp.begin() + static_cast<std::ptrdiff_t>(length));
  return true;
}

bool Ipv4Reassembler::add(std::span<const uint8_t> ip, double time, UdpDatagram& out) {
  if (ip.size() < 20 || (ip[0] >> 4) != 4) return false;
  const std::size_t header = static_cast<std::size_t>(ip[0] & 0x0f) * 4;
  const std::size_t total = be16(ip.data() + 2);
  if (header < 20 || total < header || total > ip.size()) return false;
  if (ip[9] != kProtoUdp) return false;
  const uint32_t src = be32(ip.data() + 12);
  const uint32_t dst = be32(ip.data() + 16);
  const uint16_t flags_offset = be16(ip.data() + 6);
  const bool more = (flags_offset & 0x2000) != 0;
  const std::size_t offset = static_cast<std::size_t>(flags_offset & 0x1fff) * 8;
  std::span<const uint8_t> body = ip.subspan(header, total - header);
  if (!more && offset == 0) return parse_udp(body, src, dst, time, out);

  if (offset + body.size() > kMaxDatagram) return false;
  const Key key{src, dst, be16(ip.data() + 4), ip[9]};
  auto it = std::find_if(pending_.begin(), pending_.end(),
                         [&](const Pending& p) { return p.used && p.key == key; });
  if (it == pending_.end()) {
    it = std::find_if(pending_.begin(), pending_.end(), [](const Pending& p) { return !p.used; });
    if (it == pending_.end()) {
      if (pending_.size() < kMaxPending) {
        it = pending_.emplace(pending_.end());
      } else {
        it = std::min_element(pending_.begin(), pending_.end(), [](auto& a, auto& b) {
          return a.order < b.order;
        });
        ++dropped_;  // the oldest datagram in progress is given up for this one
      }
    }
    it->used = true;
    it->key = key;
    it->data.clear();
    it->have.clear();
    it->total = -1;
    it->first_time = time;
    it->order = next_order_++;
  }
  Pending& p = *it;
  if (p.data.size() < offset + body.size()) p.data.resize(offset + body.size());
  std::copy(body.begin(), body.end(), p.data.begin() + static_cast<std::ptrdiff_t>(offset));
  p.have.emplace_back(static_cast<int>(offset), static_cast<int>(offset + body.size()));
  if (!more) p.total = static_cast<int>(offset + body.size());
  if (offset == 0) p.first_time = time;
  if (p.total < 0) return false;
  // Whole when the received ranges cover [0, total).
  std::sort(p.have.begin(), p.have.end());
  int covered = 0;
  for (const auto& [a, b] : p.have) {
    if (a > covered) return false;
    covered = std::max(covered, b);
  }
  if (covered < p.total) return false;
  p.used = false;  // the slot is free again, its buffers kept
  return parse_udp(std::span<const uint8_t>(p.data).first(static_cast<std::size_t>(p.total)), src,
                   dst, time, out);
}

struct UdpCaptureReader::Impl {
  pcap_t* handle = nullptr;
  std::string path;
  int linktype = 0;
  Ipv4Reassembler reassembler;
  UdpDatagram current;  // next_view's, its payload reused
  bool done = false;
  ~Impl() {
    if (handle) pcap_close(handle);
  }
};

UdpCaptureReader::~UdpCaptureReader() = default;
UdpCaptureReader::UdpCaptureReader(UdpCaptureReader&&) noexcept = default;
UdpCaptureReader& UdpCaptureReader::operator=(UdpCaptureReader&&) noexcept = default;

Result<UdpCaptureReader> UdpCaptureReader::open(const std::string& path) {
  char errbuf[PCAP_ERRBUF_SIZE] = {};
  pcap_t* handle = pcap_open_offline_with_tstamp_precision(path.c_str(),
                                                           PCAP_TSTAMP_PRECISION_NANO, errbuf);
  if (!handle) {
    return fail(Errc::parse, fmt::format("not a readable pcap or pcapng capture ({})", errbuf))
        .with_context(path);
  }
  UdpCaptureReader r;
  r.impl_ = std::make_unique<Impl>();
  r.impl_->handle = handle;
  r.impl_->path = path;
  r.impl_->linktype = pcap_datalink(handle);
  return r;
}

int UdpCaptureReader::linktype() const { return impl_->linktype; }

Result<std::optional<UdpDatagram>> UdpCaptureReader::next() {
  auto d = next_view();
  if (!d) return d.error();
  if (!*d) return std::optional<UdpDatagram>();
  return std::optional<UdpDatagram>(**d);
}

Result<const UdpDatagram*> UdpCaptureReader::next_view() {
  Impl& s = *impl_;
  while (!s.done) {
    pcap_pkthdr* header = nullptr;
    const u_char* data = nullptr;
    const int rc = pcap_next_ex(s.handle, &header, &data);
    if (rc == PCAP_ERROR_BREAK) break;  // end of file
    if (rc != 1) {
      s.done = true;
      return fail(Errc::parse, fmt::format("capture cut short or corrupt ({})",
                                           pcap_geterr(s.handle)))
          .with_context(s.path);
    }
    const double time = static_cast<double>(header->ts.tv_sec) + header->ts.tv_usec * 1e-9;
    auto ip = ipv4_of_frame(s.linktype, {data, header->caplen});
    if (ip.empty()) continue;
    if (s.reassembler.add(ip, time, s.current)) return &s.current;
  }
  s.done = true;
  return static_cast<const UdpDatagram*>(nullptr);
}

namespace {

void put16(std::vector<uint8_t>& b, uint16_t v) {
  b.push_back(static_cast<uint8_t>(v >> 8));
  b.push_back(static_cast<uint8_t>(v));
}
void put_le32(std::FILE* f, uint32_t v) {
  const uint8_t b[4] = {static_cast<uint8_t>(v), static_cast<uint8_t>(v >> 8),
                        static_cast<uint8_t>(v >> 16), static_cast<uint8_t>(v >> 24)};
  std::fwrite(b, 1, 4, f);
}

std::vector<uint8_t> ip_packet(uint16_t id, std::size_t offset, bool more,
                               std::span<const uint8_t> body) {
  std::vector<uint8_t> p;
  p.reserve(34 + body.size());
  // Ethernet: zero addresses, IPv4.
  p.insert(p.end(), 12, 0);
  put16(p, kEtherIpv4);
  const std::size_t start = p.size();
  p.push_back(0x45);
  p.push_back(0);
  put16(p, static_cast<uint16_t>(20 + body.size()));
  put16(p, id);
  put16(p, static_cast<uint16_t>((more ? 0x2000 : 0) | (offset / 8)));
  p.push_back(64);
  p.push_back(kProtoUdp);
  put16(p, 0);  // checksum: not checked by readers
  for (int i = 0; i < 2; ++i) {
    p.push_back(127);
    p.push_back(0);
    p.push_back(0);
    p.push_back(1);
  }
  (void)start;
  p.insert(p.end(), body.begin(), body.end());
  return p;
}

}  // namespace

Status write_udp_capture(const std::string& path, const std::vector<DatagramToWrite>& datagrams,
                         int mtu, bool fragments_reversed) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return fail(Errc::io, "cannot create the capture").with_context(path);
  put_le32(f, 0xa1b2c3d4);
  put_le32(f, 0x00040002);  // version 2.4
  put_le32(f, 0);
  put_le32(f, 0);
  put_le32(f, 262144);
  put_le32(f, DLT_EN10MB);
  uint16_t id = 1;
  for (const auto& d : datagrams) {
    std::vector<uint8_t> udp;
    put16(udp, 40000);
    put16(udp, d.dst_port);
    put16(udp, static_cast<uint16_t>(8 + d.payload.size()));
    put16(udp, 0);
    udp.insert(udp.end(), d.payload.begin(), d.payload.end());
    std::vector<std::vector<uint8_t>> frames;
    const std::size_t chunk = mtu > 28 ? (static_cast<std::size_t>(mtu) - 20) / 8 * 8 : udp.size();
    for (std::size_t off = 0; off < udp.size(); off += chunk) {
      const std::size_t n = std::min(chunk, udp.size() - off);
      frames.push_back(ip_packet(id, off, off + n < udp.size(),
                                 std::span<const uint8_t>(udp).subspan(off, n)));
    }
    ++id;
    if (fragments_reversed) std::reverse(frames.begin(), frames.end());
    const auto sec = static_cast<uint32_t>(d.time);
    const auto usec = static_cast<uint32_t>((d.time - sec) * 1e6 + 0.5);
    for (const auto& fr : frames) {
      put_le32(f, sec);
      put_le32(f, std::min<uint32_t>(usec, 999999));
      put_le32(f, static_cast<uint32_t>(fr.size()));
      put_le32(f, static_cast<uint32_t>(fr.size()));
      std::fwrite(fr.data(), 1, fr.size(), f);
    }
  }
  const bool ok = std::fclose(f) == 0;
  if (!ok) return fail(Errc::io, "cannot write the capture").with_context(path);
  return {};
}

}  // namespace lidarq::pcap
