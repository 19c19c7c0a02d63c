// Velodyne data packets into frames: the model from the product-ID byte, cross-checked by the
// packet rate; frames cut where the azimuth passes --cut-azimuth; each frame the sensor's own
// image (row = laser by elevation, column = firing within the rotation, then empty columns to
// a multiple of the cell width). The columns are re-measured when the rotation speed changes.

#include <algorithm>
#include <cmath>
#include <array>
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
// firings per packet (about 3,470 packets/s); the beam table comes from --calibration. Its
// bytes 1204-1205 are a status type and value, not a return mode: a dual-return packet is
// known by its layout, 3 firings of 4 blocks each (upper and lower strongest, then upper and
// lower last, all four at one azimuth), as velodyne_decoder's unpack_hdl64e() reads it.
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
// The rotation speed changed when this many packets in a row turn by more than kSpeedTolerance
// (relative) per block from the image's grid: a packet's own azimuths jitter far less.
constexpr int kSpeedRun = 3;
constexpr double kSpeedTolerance = 0.05;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The azimuth a packet turns per used block (every `stride`-th block), degrees; 0 when its
// azimuths cannot say (a bad block, a stopped or implausible turn). Below 0.02 degrees per
// block (18,000 firings per rotation, four times the HDL-64E's at 5 Hz) is no speed: such an
// image would only waste memory.
double packet_step(std::span<const uint8_t> p, int stride) {
  const int last = velodyne::kBlocks - stride;
  if (last <= 0 || !block_ok(p.data()) || !block_ok(p.data() + last * velodyne::kBlockBytes)) return 0;
  const double d = wrap360(block_azimuth(p, last) - block_azimuth(p, 0)) / (last / stride);
  return d >= 0.02 && d * (last / stride) < 30 ? d : 0;
}

// The azimuth steps of the last kDetectPackets packets, in a ring (a deque would allocate a
// node every 64 packets).
class RecentSteps {
 public:
  void push(double step) { steps_[next_++ % kDetectPackets] = step; }
  std::size_t size() const { return std::min(next_, kDetectPackets); }
  /// The last n steps (n <= size()), oldest first.
  std::vector<double> last(std::size_t n) const {
    std::vector<double> out;
    for (std::size_t k = next_ - n; k < next_; ++k) out.push_back(steps_[k % kDetectPackets]);
    return out;
  }

 private:
  std::array<double, kDetectPackets> steps_{};
  std::size_t next_ = 0;  // pushes so far
};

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
    const uint8_t return_mode = first[velodyne::kReturnModeOffset];
    dual_ = return_mode == velodyne::kDual;
    return_warning_ = single_return_warning(options_.return_choice, dual_,
                                            return_mode == velodyne::kLast ? "last return mode"
                                                                           : "strongest return mode");
    stride_ = dual_ ? 2 : 1;
    const Model* by_id = velodyne::model_by_product_id(id);
    const Model* forced = velodyne::model_by_sensor(options_.sensor);
    const int used_blocks = velodyne::kBlocks / stride_;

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
      block_us = median(std::move(dt)) / used_blocks;
      double best = 0.1;  // within 10 %
      for (const Model& m : velodyne::models()) {
        const double err = std::abs(block_us / (m.firing_us * m.firings_per_block) - 1.0);
        if (err < best) {
          best = err;
          by_timing = &m;
        }
      }
    }
    const double block_step = held_step();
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
                      id, by_id->name, rate_text, block_step, by_timing->name, by_timing->name)};
    } else {
      model_ = by_id;
    }
    distance_unit_m_ = model_->distance_unit_m;
    elevation_.assign(model_->elevation_deg.begin(), model_->elevation_deg.end());
    rot_correction_.assign(model_->azimuth_offset_deg.begin(), model_->azimuth_offset_deg.end());
    // Without two packets to measure, the nominal 10 Hz.
    return begin_decoding(block_step > 0 ? block_step
                                         : 3600.0 * model_->firing_us * model_->firings_per_block * 1e-6);
  }

  // The median azimuth step per used block of the held packets (0 when none says).
  double held_step() const {
    std::vector<double> steps;
    for (const Held& h : held_)
      if (const double s = packet_step(h.payload, stride_); s > 0) steps.push_back(s);
    return median(std::move(steps));
  }

  // The HDL-64E: the beam table and corrections of its calibration file, the step from its
  // pairs, dual returns from the layout.
  Status start_hdl64() {
    if (options_.calibration.empty())
      return fail(Errc::invalid_argument,
                  "an HDL-64E capture (blocks 0xDDFF) is decoded with its unit's calibration: "
                  "--calibration db.xml");
    auto cal = velodyne::read_hdl64_calibration(options_.calibration);
    if (!cal) return cal.error();
    model_ = &kHdl64e;
    calibration_ = std::move(cal).value();
    distance_unit_m_ = calibration_->distance_unit_m;
    elevation_.clear();
    rot_correction_.clear();
    for (const auto& l : calibration_->lasers) {
      elevation_.push_back(l.vert_deg);
      rot_correction_.push_back(l.rot_deg);
    }
    // Two lasers at one elevation would be two rows at one angle.
    std::vector<double> sorted = elevation_;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
      return fail(Errc::invalid_argument, "two lasers of the calibration have one elevation")
          .with_context(options_.calibration);
    // Dual: the upper blocks 0 and 2 carry the same firing.
    std::size_t same = 0;
    for (const Held& h : held_)
      if (block_ok(h.payload.data() + 2 * velodyne::kBlockBytes) &&
          block_azimuth(h.payload, 0) == block_azimuth(h.payload, 2))
        ++same;
    dual64_ = 2 * same > held_.size();
    return_warning_ = single_return_warning(options_.return_choice, dual64_, "single return");
    stride_ = dual64_ ? 4 : 2;
    const double step = held_step();
    return begin_decoding(step > 0 ? step : 0.1728);  // 600 rpm at about 20,800 firings/s
  }

  Status begin_decoding(double block_step) {
    set_grid(block_step / model_->firings_per_block);
    std::vector<Held> held = std::move(held_);
    held_.clear();
    for (const Held& h : held) decode(h.payload, h.time);
    return {};
  }

  // The image's columns for a firing every `firing_step` degrees: one per firing of a
  // rotation, then empty ones to a multiple of the cell width (so the cells divide them).
  void set_grid(double firing_step) {
    firing_step_ = firing_step;
    firings_per_rotation_ = std::max<int64_t>(1, std::llround(360.0 / firing_step_));
    column_step_ = 360.0 / static_cast<double>(firings_per_rotation_);
    cols_ = static_cast<int>((firings_per_rotation_ + cell_cols_ - 1) / cell_cols_ * cell_cols_);
    geometry_ = geometry_from_elevations(elevation_, cols_, &row_of_laser_);
  }

  void new_frame(double timestamp) {
    std::optional<FrameWarning> regrid;
    if (off_grid_ >= kSpeedRun) {
      // The rotation speed changed: this frame's columns are measured again, from the packets
      // at the new speed.
      const int64_t before = firings_per_rotation_;
      const int before_cols = cols_;
      const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(off_grid_), recent_.size());
      set_grid(median(recent_.last(n)) / model_->firings_per_block);
      off_grid_ = 0;
      regrid = FrameWarning{
          "rotation_speed_change",
          fmt::format("the rotation speed changed: {} firings per rotation in {} columns (was {} "
                      "in {})",
                      firings_per_rotation_, cols_, before, before_cols)};
    }
    frame_.emplace(new_frame_of(geometry_));
    frame_->timestamp = timestamp;
    frame_->completeness.columns_expected = firings_per_rotation_;
    if (regrid) frame_->warnings.push_back(*regrid);
    seen_.assign(static_cast<std::size_t>(cols_), 0);
    present_ = 0;
    last_rel_ = -1;
    firing_col_ = -1;
    speed_changed_ = false;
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
    if (first_ && return_warning_) f.warnings.push_back(*return_warning_);
    add_completeness_warnings(f);
    ready.push_back(std::move(f));
    frame_.reset();
    first_ = false;
  }

  // The azimuth one packet covers at the grid's speed.
  double packet_span() const {
    return firing_step_ * model_->firings_per_block * (velodyne::kBlocks / stride_);
  }

  double sensor_time(const uint8_t* p, double arrival) const {
    return time_past_hour(le32(p + velodyne::kTimestampOffset) * 1e-6, arrival);
  }

  // Follows the packets' own azimuth step: a run of packets off the grid is a new speed.
  void measure_speed(std::span<const uint8_t> p) {
    const double step = packet_step(p, stride_);
    packet_step_ = step;
    if (!(step > 0)) return;
    recent_.push(step);
    const double grid = firing_step_ * model_->firings_per_block;
    off_grid_ = std::abs(step / grid - 1.0) > kSpeedTolerance ? off_grid_ + 1 : 0;
  }

  void decode(std::span<const uint8_t> p, double arrival) {
    const Model& m = *model_;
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
    measure_speed(p);
    bool packet_counted = false;
    for (int b = 0; b < velodyne::kBlocks; b += stride_) {
      const uint8_t* block = p.data() + b * velodyne::kBlockBytes;
      if (!block_ok(block)) continue;
      const double az = block_azimuth(p, b);
      // The azimuth to the next used block, for the VLP-16's second firing.
      double step = firing_step_ * m.firings_per_block;
      if (b + stride_ < velodyne::kBlocks && block_ok(block + stride_ * velodyne::kBlockBytes))
        step = wrap360(block_azimuth(p, b + stride_) - az);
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
        place_firing(p, b, f, firing_az, rel);
      }
    }
  }

  void count_packet(double rel0, uint32_t stamp, double first_az) {
    Completeness& c = frame_->completeness;
    ++c.packets;
    if (off_grid_ >= kSpeedRun && !speed_changed_) {
      // The speed changed inside this frame: its grid is the old speed's, so some columns stay
      // empty (faster) or keep one of two firings (slower); none is placed wrong.
      speed_changed_ = true;
      frame_->warnings.push_back(
          {"rotation_speed_change",
           fmt::format("the rotation speed changed inside the frame, from {} to about {} "
                       "firings per rotation: its columns are the old speed's; the next frame's "
                       "are measured again",
                       firings_per_rotation_,
                       std::llround(360.0 * model_->firings_per_block / packet_step_))});
    }
    if (have_prev_ && c.packets > 1) {
      const double gap = wrap360(rel0 - prev_rel0_);
      // What the packet before covered at its own speed (the grid's when it could not say).
      const double span = prev_span_ > 0 ? prev_span_ : packet_span();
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
    prev_span_ = packet_step_ * (velodyne::kBlocks / stride_);
  }

  // The return a pixel keeps of a channel's two (dual) or one: `last` and `strongest` point at
  // the channel's 3 bytes (distance, intensity); `strongest` is null in single-return mode.
  const uint8_t* chosen_return(const uint8_t* last, const uint8_t* strongest) const {
    if (!strongest) return last;
    switch (options_.return_choice) {
      case ReturnChoice::strongest: return strongest;
      case ReturnChoice::last: return last;
      case ReturnChoice::nearest: break;
    }
    const uint16_t a = le16(last), b = le16(strongest);
    return b != 0 && (a == 0 || b < a) ? strongest : last;
  }

  void place_firing(std::span<const uint8_t> p, int b, int f, double firing_az, double rel) {
    const Model& m = *model_;
    // The column is the firing's index within the rotation: the frame's first firing's from
    // its azimuth, each next one's counted on from the one before by the azimuth between them
    // in firing steps (1 but after a dropped packet). Jitter of the azimuths below half a step
    // moves no firing, where a column from each firing's own azimuth put some in a neighbour's
    // column and left others empty (the columns are more than the firings).
    int fc;
    if (firing_col_ < 0) fc = static_cast<int>(std::floor(rel / column_step_));
    else fc = firing_col_ + static_cast<int>(std::llround((rel - firing_rel_) / column_step_));
    fc = std::clamp(fc, 0, cols_ - 1);
    firing_col_ = fc;
    firing_rel_ = rel;
    if (!seen_[static_cast<std::size_t>(fc)]) {
      seen_[static_cast<std::size_t>(fc)] = 1;
      ++present_;
    }
    const uint8_t* upper = p.data() + b * velodyne::kBlockBytes;
    const auto data = [](const uint8_t* block) { return block + 4; };
    // The HDL-64E's lasers 32..63 are in the lower block of the pair; its dual packets repeat
    // the pair with the last returns.
    const bool hdl64 = calibration_.has_value();
    const bool lower_ok = hdl64 && lower_block_ok(upper + velodyne::kBlockBytes);
    const bool second_ok = dual64_ && block_ok(upper + 2 * velodyne::kBlockBytes) &&
                           lower_block_ok(upper + 3 * velodyne::kBlockBytes);
    RangeImage& im = frame_->image;
    for (int l = 0; l < m.lasers; ++l) {
      if (hdl64 && l >= 32 && !lower_ok) break;
      const uint8_t* bank = hdl64 && l >= 32 ? upper + velodyne::kBlockBytes : upper;
      const int ch = hdl64 ? l % 32 : f * m.lasers + l;
      const uint8_t* ret;
      if (dual_) {
        // The first block of a pair holds the last return, the second the strongest.
        ret = chosen_return(data(upper) + 3 * ch, data(upper + velodyne::kBlockBytes) + 3 * ch);
      } else if (dual64_) {
        ret = second_ok ? chosen_return(data(bank + 2 * velodyne::kBlockBytes) + 3 * ch,
                                        data(bank) + 3 * ch)
                        : data(bank) + 3 * ch;
      } else {
        ret = data(bank) + 3 * ch;
      }
      const uint16_t d = le16(ret);
      if (d == 0) continue;
      const std::size_t li = static_cast<std::size_t>(l);
      const double rot = rot_correction_.empty() ? 0.0 : rot_correction_[li];
      // A laser's return lies at the block azimuth less its rotCorrection (VeloView's and the
      // ROS driver's convention; the VLP-32C table is in it too).
      // (rotCorrection in columns, a whole rotation's firings added or taken where it wraps).
      int col = fc;
      if (rot != 0.0) {
        col = fc - static_cast<int>(std::llround(rot / column_step_));
        if (col < 0) col += static_cast<int>(firings_per_rotation_);
        else if (col >= firings_per_rotation_) col -= static_cast<int>(firings_per_rotation_);
        col = std::clamp(col, 0, cols_ - 1);
      }
      const std::size_t idx = static_cast<std::size_t>(row_of_laser_[li]) * cols_ + static_cast<std::size_t>(col);
      if (im.range[idx] > 0) continue;  // a column already filled keeps its first firing
      if (hdl64) {
        const auto pt = velodyne::calibrated_point(calibration_->lasers[li], distance_unit_m_, d,
                                                   ret[2], firing_az);
        im.range[idx] = static_cast<float>(std::sqrt(pt.x * pt.x + pt.y * pt.y + pt.z * pt.z));
        im.intensity[idx] = static_cast<float>(pt.intensity);
      } else {
        im.range[idx] = static_cast<float>(d * distance_unit_m_);
        im.intensity[idx] = ret[2];
      }
    }
  }

  CaptureOptions options_;
  int cell_cols_;
  std::vector<Held> held_;
  const Model* model_ = nullptr;
  std::optional<velodyne::Hdl64Calibration> calibration_;  // the HDL-64E's db.xml
  std::vector<double> elevation_, rot_correction_;  // per laser
  double distance_unit_m_ = 0.002;
  bool dual_ = false;    // VLP-16/32C, HDL-32E dual: block pairs (last, strongest)
  bool dual64_ = false;  // HDL-64E dual: groups of 4 blocks
  int stride_ = 1;       // blocks from one firing's first block to the next firing's
  std::optional<FrameWarning> model_warning_;
  std::optional<FrameWarning> return_warning_;  // --return on a single-return stream
  double firing_step_ = 0;
  int64_t firings_per_rotation_ = 0;
  double column_step_ = 1;  // 360 / firings_per_rotation_: a column's azimuth
  int cols_ = 0;
  int firing_col_ = -1;    // the column of the frame's last firing (-1: none yet)
  double firing_rel_ = 0;  // and its azimuth past the cut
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
  double prev_span_ = 0;
  uint32_t prev_stamp_ = 0;
  double prev_az_ = -1;
  // The rotation speed: the last packets' steps, how many in a row are off the grid.
  RecentSteps recent_;
  double packet_step_ = 0;
  int off_grid_ = 0;
  bool speed_changed_ = false;  // this frame is marked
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
