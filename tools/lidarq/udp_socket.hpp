#pragma once
// UDP sockets for the live sensor stream and its replay (IPv4; an address and a port).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::cli {

/// An IPv4 address and port as "[ADDR:]PORT" spells it (ADDR absent: 0.0.0.0).
struct UdpEndpoint {
  std::string address = "0.0.0.0";
  int port = 0;
};
/// Parses "[ADDR:]PORT"; an error names the text.
Result<UdpEndpoint> parse_endpoint(const std::string& text);

/// A UDP socket, closed on destruction.
class UdpSocket {
 public:
  UdpSocket() = default;
  ~UdpSocket();
  UdpSocket(UdpSocket&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  UdpSocket& operator=(UdpSocket&& o) noexcept;
  /// A socket bound to `at`, for receiving (a 4 MB receive buffer: a frame's burst fits).
  static Result<UdpSocket> bind(const UdpEndpoint& at);
  /// A socket that sends to `to`.
  static Result<UdpSocket> connect(const UdpEndpoint& to);
  /// Waits up to `timeout_ms` for a datagram; its size (0: none came). `buffer` holds it.
  Result<std::size_t> receive(std::vector<uint8_t>& buffer, int timeout_ms);
  /// Sends one datagram.
  Status send(std::span<const uint8_t> payload);

 private:
  explicit UdpSocket(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace lidarq::cli
