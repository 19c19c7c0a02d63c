// `lidarq replay-udp CAPTURE --to ADDR:PORT`: sends a capture's sensor packets as a live
// sensor would, at the recorded rate, optionally dropping, reordering or replacing them by
// junk, so the live path (`lidarq monitor --udp`) is tested end to end.

#include <chrono>
#include <iostream>
#include <memory>
#include <optional>
#include <random>
#include <thread>

#include <fmt/format.h>

#include "commands.hpp"
#include "io/pcap/udp_capture.hpp"
#include "options.hpp"
#include "udp_socket.hpp"

namespace lidarq::cli {

namespace {

struct ReplayUdpOptions {
  std::string capture;
  std::string to;
  double rate = 1.0;
  double drop = 0, reorder = 0, junk = 0;
  unsigned seed = 1;
  int port = 0;
};

bool is_sensor_port(int port, int wanted) {
  return wanted > 0 ? port == wanted : port == 2368 || port == 7502;
}

int run_replay_udp(ReplayUdpOptions& o) {
  for (double p : {o.drop, o.reorder, o.junk})
    if (!(p >= 0 && p <= 1)) return usage_error("--drop, --reorder and --junk are in 0..1");
  if (!(o.rate >= 0)) return usage_error("--rate must be >= 0 (0: as fast as possible)");
  auto to = parse_endpoint(o.to);
  if (!to) return usage_error("--to: " + to.error().message);
  auto reader = pcap::UdpCaptureReader::open(o.capture);
  if (!reader) return failed(reader.error().message);
  auto socket = UdpSocket::connect(*to);
  if (!socket) return failed(socket.error().message);
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> u(0, 1);
  using Clock = std::chrono::steady_clock;
  const auto wall0 = Clock::now();
  std::optional<double> t0;
  std::optional<std::vector<uint8_t>> held;  // a datagram sent after the next one
  uint64_t sent = 0, dropped = 0, reordered = 0, junked = 0;
  auto send = [&](const std::vector<uint8_t>& d) {
    ++sent;
    return socket->send(d);
  };
  while (true) {
    auto next = reader->next();
    if (!next) {
      std::cerr << "lidarq: replay-udp: " << next.error().message << '\n';
      break;
    }
    if (!next->has_value()) break;
    pcap::UdpDatagram& d = **next;
    if (!is_sensor_port(d.dst_port, o.port)) continue;
    if (!t0) t0 = d.time;
    if (o.rate > 0) {
      std::this_thread::sleep_until(
          wall0 + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double>((d.time - *t0) / o.rate)));
    }
    if (u(rng) < o.drop) {
      ++dropped;
      continue;
    }
    if (u(rng) < o.junk) {
      ++junked;
      std::vector<uint8_t> bytes(1 + rng() % 1500);
      for (auto& b : bytes) b = static_cast<uint8_t>(rng());
      d.payload = std::move(bytes);
    }
    if (!held && u(rng) < o.reorder) {
      ++reordered;
      held = std::move(d.payload);
      continue;
    }
    if (auto ok = send(d.payload); !ok) return failed(ok.error().message);
    if (held) {
      if (auto ok = send(*held); !ok) return failed(ok.error().message);
      held.reset();
    }
  }
  if (held) (void)send(*held);
  std::cerr << fmt::format("lidarq: replay-udp: sent {} datagrams to {}:{} ({} dropped, {} "
                           "reordered, {} junk)\n",
                           sent, to->address, to->port, dropped, reordered, junked);
  return kExitOk;
}

}  // namespace

Command add_replay_udp_command(CLI::App& parent) {
  auto o = std::make_shared<ReplayUdpOptions>();
  CLI::App* app = parent.add_subcommand(
      "replay-udp", "Send a capture's sensor packets over UDP at the recorded rate");
  app->add_option("CAPTURE", o->capture, "The capture (.pcap, .pcapng)")->required();
  app->add_option("--to", o->to, "ADDR:PORT to send to (127.0.0.1:2368)")->required();
  app->add_option("--rate", o->rate, "Times the recorded rate (default 1; 0: no pacing)");
  app->add_option("--drop", o->drop, "Drop each packet with this probability");
  app->add_option("--reorder", o->reorder, "Send a packet after the next with this probability");
  app->add_option("--junk", o->junk, "Replace a packet by random bytes with this probability");
  app->add_option("--seed", o->seed, "Seed of the random choices (default 1)");
  app->add_option("--port", o->port,
                  "Send the datagrams to this destination port of the capture (default: 2368 "
                  "and 7502, Velodyne's and Ouster's)");
  return {app, [o] { return run_replay_udp(*o); }};
}

}  // namespace lidarq::cli
