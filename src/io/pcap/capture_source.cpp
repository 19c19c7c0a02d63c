// A capture file read front to back: datagrams on the sensor's port go to the vendor's stream,
// frames come out as they complete.

#include "io/pcap/capture_source.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "io/pcap/lidar_stream.hpp"
#include "io/pcap/udp_capture.hpp"
#include "lidarq/quote_bytes.hpp"
#include "lidarq/sensors.hpp"

namespace lidarq::pcap {

namespace fs = std::filesystem;

namespace {

Result<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(Errc::io, "cannot open the Ouster metadata").with_context(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class CaptureSource final : public FrameSource {
 public:
  CaptureSource(std::string path, UdpCaptureReader reader, FrameSetup setup,
                CaptureOptions options, std::string meta_path)
      : path_(std::move(path)),
        reader_(std::move(reader)),
        setup_(std::move(setup)),
        options_(std::move(options)),
        meta_path_(std::move(meta_path)) {}

  std::optional<Result<SourceFrame>> next() override { return next_of_next_into(); }

  Result<bool> next_into(SourceFrame& out) override {
    while (true) {
      if (stream_ && !stream_->ready.empty()) {
        CaptureFrame& f = stream_->ready.front();
        if (truncated_ && stream_->ready.size() == 1) {
          // The record and the stderr line name the file already: the message without it.
          std::string message = truncated_->message;
          const std::string named = quote_bytes(path_) + ": ";
          if (message.starts_with(named)) message.erase(0, named.size());
          f.warnings.push_back({"truncated_capture", std::move(message)});
          if (f.completeness.partial.empty()) f.completeness.partial = "last";
        }
        const SensorIdentity id = stream_->identity();
        if (auto w = preset_warning(id)) f.warnings.push_back(*w);
        take_source_frame(f, index_++, id, out);
        stream_->recycle(std::move(f));
        stream_->ready.pop_front();
        return true;
      }
      if (done_) return false;
      if (auto failed = pump(); !failed) return error(failed.error());
    }
  }

  const std::optional<SourceError>& last_error() const override { return error_; }
  std::string kind() const override { return stream_ ? stream_->kind() : "pcap"; }

  // The whole capture, read again from the start: sensor, ports, frames, partial frames.
  Result<std::string> summary_json() override {
    auto reader = UdpCaptureReader::open(path_);
    if (!reader) return reader.error();
    CaptureSource again(path_, std::move(reader).value(), setup_, options_, meta_path_);
    int64_t frames = 0, incomplete = 0;
    while (auto f = again.next()) {
      if (!*f) return f->error();
      ++frames;
      if (!(**f).warnings.empty()) ++incomplete;
    }
    nlohmann::ordered_json j;
    j["kind"] = again.kind();
    const SensorIdentity id = again.stream_ ? again.stream_->identity() : SensorIdentity{};
    j["sensor"] = {{"vendor", id.vendor}, {"model", id.model},
                   {"serial", id.serial.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(id.serial)}};
    j["port"] = again.port_;
    nlohmann::ordered_json ports = nlohmann::ordered_json::object();
    for (const auto& [p, n] : again.ports_) ports[std::to_string(p)] = n;
    j["datagrams_by_port"] = std::move(ports);
    j["frames"] = frames;
    j["frames_with_warnings"] = incomplete;
    if (!meta_path_.empty() && id.vendor == "ouster") j["meta"] = meta_path_;
    return j.dump();
  }

 private:
  // A frame of a sensor that has a preset, scored with another preset's setup (no --sensor, or
  // the wrong one): its cell, calibration and beam checks are not this sensor's. None for a
  // custom setup (--elevations, --rows, ...), which the user chose.
  std::optional<FrameWarning> preset_warning(const SensorIdentity& id) const {
    const std::string preset = preset_for_model(id.vendor, id.model);
    if (preset.empty() || preset == setup_.sensor || setup_.sensor == kCustomSensor) return {};
    return FrameWarning{
        "sensor_preset",
        fmt::format("the capture is {} {}, lidarq's preset {}, but the setup is {}'s (cells "
                    "{}x{}): give --sensor {} for this sensor's cell and beam table",
                    id.vendor == "ouster" ? "an Ouster" : "a Velodyne", id.model, preset,
                    setup_.sensor, setup_.metric.cell_rows, setup_.metric.cell_cols, preset)};
  }

  Error error(const Error& e) {
    done_ = true;
    error_ = SourceError{index_, e, true, "{}"};
    return e;
  }

  // Reads datagrams until a frame is ready or the capture ends.
  Status pump() {
    while (!stream_ || stream_->ready.empty()) {
      auto d = reader_.next_view();
      if (!d) {
        // A capture cut short: the frames read so far stand, the last one is marked.
        truncated_ = d.error();
        return end();
      }
      if (!*d) return end();
      const UdpDatagram& g = **d;
      ++ports_[g.dst_port];
      if (!stream_) LIDARQ_TRY(choose(g));
      if (!stream_ || g.dst_port != port_) continue;
      if (auto ok = stream_->add(g.payload, g.time); !ok) return ok.error().with_context(path_);
    }
    return {};
  }

  Status end() {
    done_ = true;
    if (!stream_) {
      if (truncated_) return *truncated_;
      return fail(Errc::parse, no_packets_message()).with_context(path_);
    }
    if (auto ok = stream_->finish(); !ok) return ok.error().with_context(path_);
    if (stream_->ready.empty() && index_ == 0)
      return fail(Errc::parse, no_packets_message()).with_context(path_);
    return {};
  }

  std::string no_packets_message() const {
    std::string ports;
    for (const auto& [p, n] : ports_) ports += fmt::format("{}{} ({})", ports.empty() ? "" : ", ", p, n);
    const std::string want =
        options_.port > 0 ? std::to_string(options_.port)
                          : meta_path_.empty() ? std::to_string(kVelodyneDataPort)
                                               : fmt::format("{}/{}", kVelodyneDataPort, ouster_port_);
    // Ouster packets are known only through their metadata.
    const bool ouster_unread = meta_path_.empty() && ports_.count(kOusterLidarPort) > 0;
    return fmt::format("no Velodyne or Ouster packets on port {}; saw ports {}{}", want,
                       ports.empty() ? fmt::format("none ({})", no_ipv4_reason(reader_.linktype()))
                                     : ports,
                       ouster_unread ? " (Ouster packets on 7502 need their metadata: --meta "
                                       "FILE or NAME.json beside the capture)"
                                     : "");
  }

  // Picks the vendor from the first datagram that is one's.
  Status choose(const UdpDatagram& g) {
    if (!meta_path_.empty() && ouster_port_ == 0) {
      auto text = read_text(meta_path_);
      if (!text) return text.error();
      meta_text_ = std::move(text).value();
      ouster_port_ = options_.port > 0 ? options_.port : ouster_meta_port(meta_text_);
    }
    const int velodyne_port = options_.port > 0 ? options_.port : kVelodyneDataPort;
    if (g.dst_port == velodyne_port && looks_like_velodyne(g.payload)) {
      stream_ = make_velodyne_stream(options_, setup_);
      port_ = velodyne_port;
    } else if (!meta_path_.empty() && g.dst_port == ouster_port_) {
      auto s = make_ouster_stream(meta_text_, meta_path_, options_, setup_);
      if (!s) return s.error().with_context(path_);
      stream_ = std::move(s).value();
      port_ = ouster_port_;
    }
    return {};
  }

  std::string path_;
  UdpCaptureReader reader_;
  FrameSetup setup_;
  CaptureOptions options_;
  std::string meta_path_;
  std::string meta_text_;
  int ouster_port_ = 0;
  int port_ = 0;
  std::unique_ptr<LidarStream> stream_;
  std::map<int, uint64_t> ports_;
  std::optional<Error> truncated_;
  bool done_ = false;
  int64_t index_ = 0;
  std::optional<SourceError> error_;
};

}  // namespace

std::string ouster_meta_for(const std::string& path, const CaptureOptions& options) {
  if (!options.meta.empty()) return options.meta;
  const fs::path p(path);
  fs::path beside = p;
  beside.replace_extension(".json");
  std::error_code ec;
  if (fs::is_regular_file(beside, ec)) return beside.string();
  // Captures are often named after their metadata with a suffix (NAME_lb_n3.pcap).
  const std::string stem = p.stem().string();
  std::string best;
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".json") continue;
    const std::string s = e.path().stem().string();
    if (s.size() > best.size() && stem.compare(0, s.size(), s) == 0) best = s;
  }
  return best.empty() ? std::string() : (dir / (best + ".json")).string();
}

Result<std::unique_ptr<FrameSource>> open_capture(const std::string& path, const FrameSetup& setup,
                                                  const CaptureOptions& options) {
  auto reader = UdpCaptureReader::open(path);
  if (!reader) return reader.error();
  std::string meta = ouster_meta_for(path, options);
  if (!options.meta.empty()) {
    std::error_code ec;
    if (!fs::is_regular_file(options.meta, ec))
      return fail(Errc::io, "cannot open the Ouster metadata (--meta)").with_context(options.meta);
  }
  return std::unique_ptr<FrameSource>(std::make_unique<CaptureSource>(
      path, std::move(reader).value(), setup, options, std::move(meta)));
}

}  // namespace lidarq::pcap
