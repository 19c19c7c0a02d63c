// Ouster lidar packets into frames: assembled by frame_id, columns placed by measurement_id
// when their status says valid, destaggered with pixel_shift_by_row.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include <fmt/format.h>

#include "io/ouster/ouster_meta.hpp"
#include "lidarq/quote_bytes.hpp"
#include "io/pcap/lidar_stream.hpp"
#include "io/pcap/stream_support.hpp"

namespace lidarq::pcap {

namespace {

using ouster::Profile;

uint64_t le_n(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = v << 8 | p[i];
  return v;
}

class OusterStream final : public LidarStream {
 public:
  OusterStream(ouster::Meta meta, std::string meta_name, CaptureOptions options,
               bool use_reflectivity)
      : meta_(std::move(meta)),
        meta_name_(std::move(meta_name)),
        options_(std::move(options)),
        use_reflectivity_(use_reflectivity) {
    geometry_ = geometry_from_elevations(meta_.altitude_deg, meta_.cols, &row_of_beam_);
  }

  Status add(std::span<const uint8_t> p, double) override {
    if (p.size() != meta_.packet_bytes()) {
      if (packets_ == 0) {
        return fail(Errc::invalid_argument,
                    fmt::format("the metadata {} does not match the capture: it describes {} "
                                "packets of {} beams x {} columns ({} bytes), the capture's on "
                                "port {} are {} bytes",
                                meta_name_, ouster::to_string(meta_.profile), meta_.beams,
                                meta_.cols_per_packet, meta_.packet_bytes(), port(), p.size()));
      }
      ++foreign;
      return {};
    }
    const bool legacy = meta_.profile == Profile::legacy;
    const uint8_t* cols = p.data() + (legacy ? 0 : 32);
    uint16_t frame_id = 0;
    if (legacy) {
      frame_id = le16(cols + 10);
    } else {
      frame_id = le16(p.data() + 2);
      const uint64_t init_id = le_n(p.data() + 4, 3);
      const uint64_t sn = le_n(p.data() + 7, 5);
      if (packets_ == 0) LIDARQ_TRY(check_identity(init_id, sn));
    }
    ++packets_;
    const uint16_t m0 = le16(cols + 8);  // measurement_id of the first column
    if (m0 >= meta_.cols) {  // before the straggler test: the rest of a frame is not a straggler
      return fail(Errc::invalid_argument,
                  fmt::format("the metadata {} does not match the capture: it says {} columns "
                              "per frame, a packet carries column {}",
                              meta_name_, meta_.cols, m0));
    }
    LIDARQ_TRY(check_column_period(le_n(cols, 8), m0));
    if (!frame_ && have_prev_frame_ && frame_id == prev_frame_id_) {
      // A packet of the frame finished when its last column came: every column was there, so
      // it is a duplicate, counted in the next frame (as a late packet of the frame before is).
      ++late_duplicates_;
      return {};
    }
    if (frame_ && frame_id != frame_id_) {
      if (frame_id == prev_frame_id_ && have_prev_frame_) {
        ++frame_->completeness.out_of_order;  // a late packet of the frame before: dropped
        return {};
      }
      emit(false);
    }
    if (!frame_) new_frame(frame_id);
    Completeness& c = frame_->completeness;
    if (last_m0_ >= 0) {
      if (m0 == last_m0_) {
        ++c.duplicate;
        return {};
      }
      if (m0 < last_m0_) {
        ++c.out_of_order;
        if (c.missing_packets > 0) --c.missing_packets;
      } else {
        const int gap = (m0 - last_m0_) / meta_.cols_per_packet;
        if (gap > 1) c.missing_packets += static_cast<uint64_t>(gap - 1);
        last_m0_ = m0;
      }
    } else {
      last_m0_ = m0;
    }
    ++c.packets;
    for (int k = 0; k < meta_.cols_per_packet; ++k) place_column(cols + k * meta_.column_bytes());
    // Whole: out now, not when the next frame's first packet comes (a live sensor may stop).
    if (present_ >= c.columns_expected) emit(false);
    return {};
  }

  Status finish() override {
    if (frame_) emit(true);
    return {};
  }

  SensorIdentity identity() const override { return {"ouster", meta_.prod_line, meta_.serial}; }
  std::string kind() const override { return "ouster-pcap"; }

 private:
  int port() const { return options_.port > 0 ? options_.port : meta_.port; }

  Status check_identity(uint64_t init_id, uint64_t sn) const {
    if (meta_.init_id != 0 && init_id != 0 && init_id != meta_.init_id) {
      return fail(Errc::invalid_argument,
                  fmt::format("the metadata {} does not match the capture: it is for "
                              "initialization_id {}, the packets say {}",
                              meta_name_, meta_.init_id, init_id));
    }
    if (!meta_.serial.empty() && sn != 0 && std::to_string(sn) != meta_.serial) {
      return fail(Errc::invalid_argument,
                  fmt::format("the metadata {} does not match the capture: it is for serial "
                              "number {}, the packets say {}",
                              meta_name_, meta_.serial, sn));
    }
    return {};
  }

  // The columns' timestamps against the metadata's lidar_mode: a capture of fewer columns per
  // rotation, or another rate, than its metadata says (1024x10 under 2048x10 or 1024x20
  // metadata) has the same packets and would only look like frames missing half their columns.
  // Measured once, over the first packets that span kPeriodColumns columns.
  Status check_column_period(uint64_t ts, int m0) {
    const double expected = meta_.column_period_ns();
    if (period_checked_ || expected <= 0 || ts == 0) return {};
    if (period_ts_ == 0 || m0 <= period_m0_ || ts <= period_ts_) {
      period_ts_ = ts;  // the start, or again after a wrap or a packet out of order
      period_m0_ = m0;
      return {};
    }
    if (m0 - period_m0_ < kPeriodColumns) return {};
    period_checked_ = true;
    const double measured = static_cast<double>(ts - period_ts_) / (m0 - period_m0_);
    if (std::abs(measured / expected - 1.0) <= 0.2) return {};
    return fail(Errc::invalid_argument,
                fmt::format("the metadata {} does not match the capture: it says {} columns "
                            "at {} Hz ({:.1f} us per column), the capture's columns are {:.1f} us "
                            "apart",
                            meta_name_, meta_.cols, meta_.frame_rate_hz, expected * 1e-3,
                            measured * 1e-3));
  }

  void new_frame(uint16_t frame_id) {
    frame_.emplace(new_frame_of(geometry_));
    frame_->completeness.columns_expected = meta_.window_columns();
    frame_->completeness.duplicate = std::exchange(late_duplicates_, 0);
    frame_->intensity_field = use_reflectivity_ ? "reflectivity" : "signal";
    if (first_)
      if (auto w = single_return_warning(options_.return_choice,
                                         meta_.profile == Profile::rng19_rfl8_sig16_nir16_dual,
                                         ouster::to_string(meta_.profile)))
        frame_->warnings.push_back(*w);
    frame_id_ = frame_id;
    seen_.assign(static_cast<std::size_t>(meta_.cols), 0);
    present_ = 0;
    last_m0_ = -1;
    have_time_ = false;
  }

  void emit(bool at_end) {
    CaptureFrame& f = *frame_;
    f.completeness.columns_present = present_;
    if (present_ < f.completeness.columns_expected) {
      if (first_) f.completeness.partial = "first";
      else if (at_end) f.completeness.partial = "last";
    }
    add_completeness_warnings(f);
    ready.push_back(std::move(f));
    frame_.reset();
    prev_frame_id_ = frame_id_;
    have_prev_frame_ = true;
    first_ = false;
  }

  void place_column(const uint8_t* col) {
    const bool legacy = meta_.profile == Profile::legacy;
    const uint64_t ts = le_n(col, 8);
    const uint16_t m = le16(col + 8);
    const std::size_t header = legacy ? 16 : 12;
    const bool valid = legacy ? le32(col + header + 12 * static_cast<std::size_t>(meta_.beams)) == 0xffffffffu
                              : (le16(col + 10) & 1) != 0;
    if (!valid || m >= meta_.cols) return;
    if (seen_[m]) return;
    seen_[m] = 1;
    ++present_;
    if (!have_time_) {
      frame_->timestamp = static_cast<double>(ts) * 1e-9;
      have_time_ = true;
    }
    RangeImage& im = frame_->image;
    const uint8_t* px = col + header;
    for (int b = 0; b < meta_.beams; ++b) {
      uint32_t range_mm = 0;
      float intensity = 0;
      switch (meta_.profile) {
        case Profile::legacy: {
          const uint8_t* q = px + 12 * b;
          range_mm = le32(q) & 0xfffff;
          intensity = static_cast<float>(use_reflectivity_ ? le16(q + 4) : le16(q + 6));
          break;
        }
        case Profile::rng19_rfl8_sig16_nir16: {
          const uint8_t* q = px + 12 * b;
          range_mm = le32(q) & 0x7ffff;
          intensity = static_cast<float>(use_reflectivity_ ? q[4] : le16(q + 6));
          break;
        }
        case Profile::rng15_rfl8_nir8: {
          const uint8_t* q = px + 4 * b;
          range_mm = (le16(q) & 0x7fffu) * 8u;
          intensity = q[2];
          break;
        }
        case Profile::rng19_rfl8_sig16_nir16_dual: {
          const uint8_t* q = px + 16 * b;
          const uint32_t r1 = le32(q) & 0x7ffff;
          const uint32_t r2 = le32(q + 4) & 0x7ffff;
          bool second = false;  // the first return is the strongest
          if (options_.return_choice == ReturnChoice::nearest) second = r2 != 0 && (r1 == 0 || r2 < r1);
          if (options_.return_choice == ReturnChoice::last) second = r2 > r1;
          range_mm = second ? r2 : r1;
          intensity = static_cast<float>(use_reflectivity_ ? q[second ? 7 : 3]
                                                           : le16(q + (second ? 10 : 8)));
          break;
        }
      }
      if (range_mm == 0) continue;
      const int shift = meta_.pixel_shift[static_cast<std::size_t>(b)];
      const int v = ((m + shift) % meta_.cols + meta_.cols) % meta_.cols;
      const std::size_t idx = static_cast<std::size_t>(row_of_beam_[b]) * meta_.cols + v;
      im.range[idx] = static_cast<float>(range_mm) * 1e-3f;
      im.intensity[idx] = intensity;
    }
  }

  ouster::Meta meta_;
  std::string meta_name_;
  CaptureOptions options_;
  ImageGeometry geometry_;
  std::vector<int> row_of_beam_;
  bool use_reflectivity_ = false;
  std::optional<CaptureFrame> frame_;
  uint16_t frame_id_ = 0;
  uint16_t prev_frame_id_ = 0;
  bool have_prev_frame_ = false;
  std::vector<uint8_t> seen_;
  int64_t present_ = 0;
  int last_m0_ = -1;
  bool have_time_ = false;
  bool first_ = true;
  uint64_t packets_ = 0;
  uint64_t late_duplicates_ = 0;  // packets of a finished frame, for the next frame's count
  static constexpr int kPeriodColumns = 64;
  bool period_checked_ = false;
  uint64_t period_ts_ = 0;
  int period_m0_ = 0;
};

}  // namespace

int ouster_meta_port(const std::string& meta_json) {
  auto meta = ouster::parse_meta(meta_json);
  return meta ? meta->port : kOusterLidarPort;
}

Result<std::unique_ptr<LidarStream>> make_ouster_stream(const std::string& meta_json,
                                                        const std::string& meta_name,
                                                        const CaptureOptions& options,
                                                        const FrameSetup& setup) {
  (void)setup;  // the image is the sensor's own grid; the setup only scores it
  auto meta = ouster::parse_meta(meta_json);
  if (!meta) return meta.error().with_context(meta_name);
  // Signal where the profile has it, else reflectivity; --intensity-field chooses (each field
  // has its own scale, so its own gamma-ref).
  const bool has_signal = meta->profile != Profile::rng15_rfl8_nir8;
  const std::string& field = options.intensity_field;
  if (!field.empty() && field != "signal" && field != "reflectivity")
    return fail(Errc::invalid_argument,
                fmt::format("--intensity-field {}: an Ouster capture has signal or reflectivity",
                            quote_bytes(field)));
  if (field == "signal" && !has_signal)
    return fail(Errc::invalid_argument,
                fmt::format("--intensity-field signal: the {} profile has no signal (its "
                            "metadata {}); reflectivity it has",
                            ouster::to_string(meta->profile), meta_name));
  const bool reflectivity = field == "reflectivity" || !has_signal;
  return std::unique_ptr<LidarStream>(std::make_unique<OusterStream>(
      std::move(meta).value(), meta_name, options, reflectivity));
}

}  // namespace lidarq::pcap
