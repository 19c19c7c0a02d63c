// Velodyne data packets into frames: the model from the product-ID byte, cross-checked by the
// packet rate; frames cut where the azimuth passes --cut-azimuth; each frame the sensor's own
// image (row = laser by elevation, column = firing within the rotation).

#include <algorithm>
#include <cmath>
#include <numeric>

#include <fmt/format.h>

#include "io/pcap/lidar_stream.hpp"
#include "io/pcap/stream_support.hpp"
#include "io/velodyne/hdl64_calibration.hpp"
#include "io/velodyne/velodyne_models.hpp"

namespace lidarq::pcap {

namespace {

using velodyne::Model;

double wrap360(double a) {
  a = std::fmod(a, 360.0);
  return a < 0 ? a + 360.0 : a;
}

bool block_ok(const uint8_t* block) {
  return block[0] == 0xff && block[1] == 0xee && le16(block + 2) < 36000;
}
// The HDL-64E's lower block (lasers 32..63) of a pair.
bool lower_block_ok(const uint8_t* block) {
  return block[0] == 0xff && block[1] == 0xdd && le16(block + 2) < 36000;
}
bool has_lower_blocks(std::span<const uint8_t> p) {
  for (int b = 0; b < velodyne::kBlocks; ++b)
    if (p[b * velodyne::kBlockBytes + 1] == 0xdd) return true;
  return false;
}

// The HDL-64E S2/S3: no product ID; upper and lower blocks of 32 lasers share an azimuth, 6
// firings per packet (about 3,470 packets/s); the beam table comes from --calibration.
const Model kHdl64e{"HDL-64E", "hdl64", 0, 64, 1, 48.0, 0.002, {}, {}};
double block_azimuth(std::span<const uint8_t> p, int b) {
  return le16(p.data() + b * velodyne::kBlockBytes + 2) / 100.0;
}

// A packet held back until the model is known.
struct Held {
  std::vector<uint8_t> payload;
  double time;
};

constexpr std::size_t kDetectPackets = 24;  // packets whose timing decides the model

class VelodyneStream final : public LidarStream {
 public:
  VelodyneStream(CaptureOptions options, const FrameSetup& setup)
      : options_(std::move(options)), cell_cols_(std::max(1, setup.metric.cell_cols)) {}

  Status add(std::span<const uint8_t> payload, double time) override {
    if (!looks_like_velodyne(payload)) {
      ++foreign;
      return {};
    }
    if (!model_) {
      held_.push_back({{payload.begin(), payload.end()}, time});
      if (held_.size() < kDetectPackets) return {};
      auto started = start();
      if (!started) held_.clear();  // a live stream tries again with the next packets
      return started;
    }
    decode(payload, time);
    return {};
  }

  Status finish() override {
    if (!model_ && !held_.empty()) LIDARQ_TRY(start());
    if (frame_ && present_ > 0) emit(true);
    frame_.reset();
    return {};
  }

  SensorIdentity identity() const override {
    return {"velodyne", model_ ? model_->name : "", ""};
  }
  std::string kind() const override { return "velodyne-pcap"; }

 private:
  // Decides the model and the image, then decodes the held packets.
  Status start() {
    if (has_lower_blocks(held_.front().payload)) return start_hdl64();
    const std::vector<uint8_t>& first = held_.front().payload;
    const uint8_t id = first[velodyne::kProductIdOffset];
    return_mode_ = first[velodyne::kReturnModeOffset];
    dual_ = return_mode_ == velodyne::kDual;
    const Model* by_id = velodyne::model_by_product_id(id);
    const Model* forced = velodyne::model_by_sensor(options_.sensor);
    const int used_blocks = dual_ ? velodyne::kBlocks / 2 : velodyne::kBlocks;

    // The packet rate: microseconds per used block, from the packets' own clocks.
    std::vector<double> dt;
    for (std::size_t i = 1; i < held_.size(); ++i) {
      const double a = le32(held_[i - 1].payload.data() + velodyne::kTimestampOffset);
      const double b = le32(held_[i].payload.data() + velodyne::kTimestampOffset);
      double d = b - a;
      if (d < 0) d += 3600e6;  // the clock counts microseconds past the hour
      if (d > 0 && d < 1e5) dt.push_back(d);
    }
    const Model* by_timing = nullptr;
    double block_us = 0;
    if (!dt.empty()) {
      std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
      block_us = dt[dt.size() / 2] / used_blocks;
      double best = 0.1;  // within 10 %
      for (const Model& m : velodyne::models()) {
        const double err = std::abs(block_us / (m.firing_us * m.firings_per_block) - 1.0);
        if (err < best) {
          best = err;
          by_timing = &m;
        }
      }
    }
    // The azimuth step per used block, median over the held packets.
    std::vector<double> steps;
    for (const Held& h : held_) {
      const int last = dual_ ? velodyne::kBlocks - 2 : velodyne::kBlocks - 1;
      const double d = wrap360(block_azimuth(h.payload, last) - block_azimuth(h.payload, 0));
      if (d > 0 && d < 30) steps.push_back(d / (used_blocks - 1));
    }
    std::string rate_text = "unknown";
    if (block_us > 0) {
      rate_text = fmt::format("{:.0f} packets/s", 1e6 / (block_us * used_blocks));
    }
    if (forced) {
      model_ = forced;
    } else if (!by_id) {
      return fail(Errc::unsupported,
                  fmt::format("unknown Velodyne product ID 0x{:02x} (known: 0x21 HDL-32E, 0x22 "
                              "VLP-16, 0x28 VLP-32C; --sensor names the model)",
                              id));
    } else if (by_timing && by_timing != by_id) {
      model_ = by_timing;
      model_warning_ = FrameWarning{
          "sensor_model_mismatch",
          fmt::format("the product-ID byte 0x{:02x} names a {} but the packet rate ({}, {:.3f} "
                      "deg per block) is a {}'s: decoded as a {} (--sensor decides)",
                      id, by_id->name, rate_text, steps.empty() ? 0.0 : steps[steps.size() / 2],
                      by_timing->name, by_timing->name)};
    } else {
      model_ = by_id;
    }
    double block_step = 0;
    if (!steps.empty()) {
      std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
      block_step = steps[steps.size() / 2];
    }
    // Without two packets to measure, the nominal 10 Hz.
    if (!(block_step > 0)) block_step = 3600.0 * model_->firing_us * model_->firings_per_block * 1e-6;
    firing_step_ = block_step / model_->firings_per_block;
    elevation_.assign(model_->elevation_deg.begin(), model_->elevation_deg.end());
    azimuth_offset_.assign(model_->azimuth_offset_deg.begin(), model_->azimuth_offset_deg.end());
    distance_offset_.assign(static_cast<std::size_t>(model_->lasers), 0.0);
    return begin_decoding();
  }

  // The HDL-64E: the beam table and offsets of its calibration file, the step from its pairs.
  Status start_hdl64() {
    if (options_.calibration.empty())
      return fail(Errc::invalid_argument,
                  "an HDL-64E capture (blocks 0xDDFF) is decoded with its unit's calibration: "
                  "--calibration db.xml");
    auto cal = velodyne::read_hdl64_calibration(options_.calibration);
    if (!cal) return cal.error();
    model_ = &kHdl64e;
    pairs_ = true;
    return_mode_ = velodyne::kStrongest;
    elevation_.clear();
    azimuth_offset_.clear();
    distance_offset_.clear();
    for (const auto& l : *cal) {
      elevation_.push_back(l.vert_deg);
      azimuth_offset_.push_back(l.rot_deg);
      distance_offset_.push_back(l.dist_m);
    }
    // Two lasers at one elevation would be two rows at one angle.
    std::vector<double> sorted = elevation_;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
      return fail(Errc::invalid_argument, "two lasers of the calibration have one elevation")
          .with_context(options_.calibration);
    std::vector<double> steps;
    for (const Held& h : held_) {
      const double d = wrap360(block_azimuth(h.payload, 10) - block_azimuth(h.payload, 0));
      if (d > 0 && d < 30) steps.push_back(d / 5);
    }
    double step = 0;
    if (!steps.empty()) {
      std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
      step = steps[steps.size() / 2];
    }
    firing_step_ = step > 0 ? step : 0.1728;  // 600 rpm at about 20,800 firings/s
    return begin_decoding();
  }

  Status begin_decoding() {
    firings_per_rotation_ = std::max<int64_t>(1, std::llround(360.0 / firing_step_));
    cols_ = static_cast<int>((firings_per_rotation_ + cell_cols_ - 1) / cell_cols_ * cell_cols_);
    geometry_ = geometry_from_elevations(elevation_, cols_, &row_of_laser_);
    std::vector<Held> held = std::move(held_);
    held_.clear();
    for (const Held& h : held) decode(h.payload, h.time);
    return {};
  }

  void new_frame(double timestamp) {
    frame_.emplace();
    frame_->image = RangeImage::empty(geometry_);
    frame_->timestamp = timestamp;
    frame_->completeness.columns_expected = firings_per_rotation_;
    seen_.assign(static_cast<std::size_t>(cols_), 0);
    present_ = 0;
    last_rel_ = -1;
  }

  void emit(bool at_end) {
    CaptureFrame& f = *frame_;
    f.completeness.columns_present = present_;
    const double edge = 2 * packet_span();
    if (first_ && start_rel_ > edge) {
      f.completeness.partial = "first";  // the capture began mid-rotation
    } else if (at_end && !(start_rel_ <= edge && last_rel_ >= 360.0 - edge)) {
      f.completeness.partial = "last";  // it ended before the rotation did
    }
    if (first_ && model_warning_) f.warnings.push_back(*model_warning_);
    add_completeness_warnings(f);
    ready.push_back(std::move(f));
    frame_.reset();
    first_ = false;
  }

  double packet_span() const {
    return firing_step_ * model_->firings_per_block *
           (dual_ || pairs_ ? velodyne::kBlocks / 2 : velodyne::kBlocks);
  }

  double sensor_time(const uint8_t* p, double arrival) const {
    return time_past_hour(le32(p + velodyne::kTimestampOffset) * 1e-6, arrival);
  }

  void decode(std::span<const uint8_t> p, double arrival) {
    const Model& m = *model_;
    const int block_step = dual_ || pairs_ ? 2 : 1;
    const double first_az = block_azimuth(p, 0);
    const uint32_t stamp = le32(p.data() + velodyne::kTimestampOffset);
    if (frame_ && have_prev_ && stamp == prev_stamp_ && first_az == prev_az_) {
      ++frame_->completeness.duplicate;
      return;
    }
    const double rel0 = wrap360(first_az - options_.cut_azimuth_deg);
    if (frame_ && last_rel_ >= 0) {
      if (rel0 > last_rel_ + 180.0) {  // a late packet of the frame before
        ++frame_->completeness.out_of_order;
        return;
      }
    }
    bool packet_counted = false;
    for (int b = 0; b < velodyne::kBlocks; b += block_step) {
      const uint8_t* block = p.data() + b * velodyne::kBlockBytes;
      if (!block_ok(block)) continue;
      const double az = block_azimuth(p, b);
      // The azimuth to the next used block, for the VLP-16's second firing.
      double step = firing_step_ * m.firings_per_block;
      if (b + block_step < velodyne::kBlocks && block_ok(block + block_step * velodyne::kBlockBytes))
        step = wrap360(block_azimuth(p, b + block_step) - az);
      for (int f = 0; f < m.firings_per_block; ++f) {
        const double firing_az = az + f * step / m.firings_per_block;
        const double rel = wrap360(firing_az - options_.cut_azimuth_deg);
        if (!frame_ || (last_rel_ >= 0 && rel < last_rel_ - 180.0)) {
          if (frame_) emit(false);
          new_frame(sensor_time(p.data(), arrival));
          start_rel_ = rel;
          packet_counted = false;
        }
        if (!packet_counted) {
          count_packet(rel0, stamp, first_az);
          packet_counted = true;
        }
        last_rel_ = std::max(last_rel_, rel);
        place_firing(p, b, f, rel);
      }
    }
  }

  void count_packet(double rel0, uint32_t stamp, double first_az) {
    Completeness& c = frame_->completeness;
    ++c.packets;
    if (have_prev_ && c.packets > 1) {
      const double gap = wrap360(rel0 - prev_rel0_);
      const double span = packet_span();
      if (gap > 180.0) {
        ++c.out_of_order;
        if (c.missing_packets > 0) --c.missing_packets;  // the gap it left is filled now
        prev_stamp_ = stamp;
        prev_az_ = first_az;
        return;  // the sequence goes on from the packet before it
      }
      if (gap > 1.5 * span) c.missing_packets += static_cast<uint64_t>(std::llround(gap / span)) - 1;
    }
    have_prev_ = true;
    prev_rel0_ = rel0;
    prev_stamp_ = stamp;
    prev_az_ = first_az;
  }

  void place_firing(std::span<const uint8_t> p, int b, int f, double rel) {
    const Model& m = *model_;
    const auto col_of = [&](double r) {
      return std::min(cols_ - 1, static_cast<int>(r * cols_ / 360.0));
    };
    const int fc = col_of(rel);
    if (!seen_[static_cast<std::size_t>(fc)]) {
      seen_[static_cast<std::size_t>(fc)] = 1;
      ++present_;
    }
    const uint8_t* upper = p.data() + b * velodyne::kBlockBytes;
    // The HDL-64E's lasers 32..63 are in the lower block of the pair.
    const bool lower_ok = pairs_ && lower_block_ok(upper + velodyne::kBlockBytes);
    const uint8_t* second = dual_ ? upper + velodyne::kBlockBytes + 4 : nullptr;
    RangeImage& im = frame_->image;
    for (int l = 0; l < m.lasers; ++l) {
      if (pairs_ && l >= 32 && !lower_ok) break;
      const uint8_t* block = (pairs_ && l >= 32 ? upper + velodyne::kBlockBytes : upper) + 4;
      const int ch = pairs_ ? l % 32 : f * m.lasers + l;
      uint16_t d = le16(block + 3 * ch);
      uint8_t refl = block[3 * ch + 2];
      if (second) {
        // Dual: the first block of a pair holds the last return, the second the strongest.
        const uint16_t d2 = le16(second + 3 * ch);
        const uint8_t r2 = second[3 * ch + 2];
        const bool take_second =
            options_.return_choice == ReturnChoice::strongest
                ? true
                : options_.return_choice == ReturnChoice::last ? false
                                                                : (d2 != 0 && (d == 0 || d2 < d));
        if (take_second) {
          d = d2;
          refl = r2;
        }
      }
      if (d == 0) continue;
      const double off = azimuth_offset_.empty() ? 0.0 : azimuth_offset_[static_cast<std::size_t>(l)];
      const int col = off == 0.0 ? fc : col_of(wrap360(rel + off));
      const std::size_t idx =
          static_cast<std::size_t>(row_of_laser_[l]) * cols_ + static_cast<std::size_t>(col);
      if (im.range[idx] > 0) continue;  // a column already filled keeps its first firing
      im.range[idx] = static_cast<float>(d * m.distance_unit_m + distance_offset_[static_cast<std::size_t>(l)]);
      im.intensity[idx] = refl;
    }
  }

  CaptureOptions options_;
  int cell_cols_;
  std::vector<Held> held_;
  const Model* model_ = nullptr;
  bool pairs_ = false;  // HDL-64E: upper and lower blocks
  std::vector<double> elevation_, azimuth_offset_, distance_offset_;  // per laser
  uint8_t return_mode_ = 0;
  bool dual_ = false;
  std::optional<FrameWarning> model_warning_;
  double firing_step_ = 0;
  int64_t firings_per_rotation_ = 0;
  int cols_ = 0;
  ImageGeometry geometry_;
  std::vector<int> row_of_laser_;
  std::optional<CaptureFrame> frame_;
  std::vector<uint8_t> seen_;
  int64_t present_ = 0;
  double last_rel_ = -1;
  double start_rel_ = 0;
  bool first_ = true;
  bool have_prev_ = false;
  double prev_rel0_ = 0;
  uint32_t prev_stamp_ = 0;
  double prev_az_ = -1;
};

}  // namespace

bool looks_like_velodyne(std::span<const uint8_t> p) {
  return p.size() == velodyne::kPacketBytes && p[0] == 0xff && (p[1] == 0xee || p[1] == 0xdd);
}

std::unique_ptr<LidarStream> make_velodyne_stream(const CaptureOptions& options,
                                                  const FrameSetup& setup) {
  return std::make_unique<VelodyneStream>(options, setup);
}

}  // namespace lidarq::pcap
