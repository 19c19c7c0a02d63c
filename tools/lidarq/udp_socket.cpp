#include "udp_socket.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

namespace lidarq::cli {

Result<UdpEndpoint> parse_endpoint(const std::string& text) {
  UdpEndpoint e;
  std::string port = text;
  if (auto colon = text.rfind(':'); colon != std::string::npos) {
    e.address = text.substr(0, colon);
    port = text.substr(colon + 1);
  }
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  in_addr probe{};
  if (port.empty() || *end != '\0' || p < 1 || p > 65535 || inet_pton(AF_INET, e.address.c_str(), &probe) != 1)
    return fail(Errc::invalid_argument,
                fmt::format("'{}' is not [ADDR:]PORT (an IPv4 address, a port 1..65535)", text));
  e.port = static_cast<int>(p);
  return e;
}

namespace {

sockaddr_in address_of(const UdpEndpoint& e) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(e.port));
  inet_pton(AF_INET, e.address.c_str(), &a.sin_addr);
  return a;
}

Error socket_error(const char* what, const UdpEndpoint& e) {
  return fail(Errc::io, fmt::format("{} {}:{}: {}", what, e.address, e.port, std::strerror(errno)));
}

}  // namespace

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

UdpSocket& UdpSocket::operator=(UdpSocket&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

Result<UdpSocket> UdpSocket::bind(const UdpEndpoint& at) {
  UdpSocket s(::socket(AF_INET, SOCK_DGRAM, 0));
  if (s.fd_ < 0) return socket_error("cannot make a socket for", at);
  const int size = 4 << 20;
  setsockopt(s.fd_, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
  const int yes = 1;
  setsockopt(s.fd_, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  const sockaddr_in a = address_of(at);
  if (::bind(s.fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0)
    return socket_error("cannot listen on", at);
  return s;
}

Result<UdpSocket> UdpSocket::connect(const UdpEndpoint& to) {
  UdpSocket s(::socket(AF_INET, SOCK_DGRAM, 0));
  if (s.fd_ < 0) return socket_error("cannot make a socket for", to);
  const sockaddr_in a = address_of(to);
  if (::connect(s.fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0)
    return socket_error("cannot send to", to);
  return s;
}

Result<std::size_t> UdpSocket::receive(std::vector<uint8_t>& buffer, int timeout_ms) {
  pollfd p{fd_, POLLIN, 0};
  const int n = ::poll(&p, 1, timeout_ms);
  if (n < 0 && errno != EINTR) return fail(Errc::io, std::string("poll: ") + std::strerror(errno));
  if (n <= 0) return std::size_t{0};
  buffer.resize(65536);
  const ssize_t got = ::recv(fd_, buffer.data(), buffer.size(), 0);
  if (got < 0) {
    if (errno == EINTR || errno == EAGAIN || errno == ECONNREFUSED) return std::size_t{0};
    return fail(Errc::io, std::string("recv: ") + std::strerror(errno));
  }
  return static_cast<std::size_t>(got);
}

Status UdpSocket::send(std::span<const uint8_t> payload) {
  // A refused datagram (nobody listening yet on loopback) is not the sender's failure.
  if (::send(fd_, payload.data(), payload.size(), 0) < 0 && errno != ECONNREFUSED)
    return fail(Errc::io, std::string("send: ") + std::strerror(errno));
  return {};
}

}  // namespace lidarq::cli
