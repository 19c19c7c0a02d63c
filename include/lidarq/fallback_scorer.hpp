#pragma once
// A scorer that survives its device: it scores on the primary backend until that fails with a
// device error (is_device_error: lost device, Vulkan error, out of memory, no device), then on
// the fallback backend (cpu by default) for good. A primary that cannot be made for want of a
// device is replaced by the fallback at once, so a machine without Vulkan still scores.
//
// Frames go through start / collect as on any Scorer. While a fallback is pending, each frame
// in flight keeps its image: after a loss every frame started on the failed device (two on
// Vulkan) is rescored on the fallback, in order. The library prints nothing: the caller reads
// one warning per switch (take_warning) and, per frame, which backend produced it and what
// happened on the way (ScoredFrame).

#include <memory>
#include <optional>
#include <string>

#include "lidarq/backend.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/projector.hpp"
#include "lidarq/scorer.hpp"
#include "lidarq/slot_ring.hpp"

namespace lidarq {

/// One frame's outcome: the score (or why there is none) and where it came from.
struct ScoredFrame {
  Result<FrameScore> score = fail(Errc::internal, "not scored");
  /// The backend and device that produced the score; with an error, the last that tried.
  Backend backend = Backend::cpu;
  std::string device;
  /// One line when the fallback touched this frame: the frame whose failure made the switch,
  /// or one rescored after it; also why a device error could not be rescored. Else empty.
  std::string warning;
  /// True when the device projected the frame's points (start_points on Vulkan); false when
  /// the host did, or the frame came as an image.
  bool device_projection = false;
};

/// Where a run projects its point clouds (--projection): on the host (Projector), on the device
/// (FallbackScorer::start_points), or automatic: the device on a hardware GPU with
/// shaderFloat64, the host elsewhere (on lavapipe the host's projection is the faster).
enum class Projection { host, device, automatic };
const char* to_string(Projection p);
/// Parses "host", "device" or "auto"; nullopt otherwise.
std::optional<Projection> parse_projection(const std::string& name);

/// How to build a FallbackScorer.
struct FallbackOptions {
  /// Used for every frame after the primary fails with a device error; the failed frames are
  /// rescored with it. nullopt: no fallback (the frame fails; the primary is used again).
  std::optional<Backend> fallback = Backend::cpu;
  /// For the backends' scorers (device selector, validation log).
  ScorerOptions scorer;
  /// Empty: make_scorer(backend, scorer).
  ScorerFactory factory;
};

class FallbackScorer final : public Scorer {
 public:
  /// Resolves `requested` (Backend::automatic by resolve_backend) and makes its scorer, or,
  /// when that fails with a device error, the fallback's (take_warning says so). Fails when
  /// neither can be made, or for an error that is not the device's.
  static Result<std::unique_ptr<FallbackScorer>> create(Backend requested,
                                                        FallbackOptions options = {});

  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) override;
  /// Never fails for the frame: its error, or its rescoring, waits for collect(). Fails only
  /// when max_in_flight() frames are in flight already.
  Result<Ticket> start(const RangeImage& image, const MetricConfig& config) override;
  /// The same, keeping `image` without a copy while a fallback is pending.
  Result<Ticket> start(RangeImage&& image, const MetricConfig& config);
  /// start() for a frame whose points the scorer projects (VulkanScorer::start_points, the
  /// device projection): `frame.cloud` holds them, in the sensor frame; `geometry` is the
  /// setup's (rows from elevation). collect_frame() then fills frame.image and frame.stats
  /// from the device (read back after scoring: the host never builds the image). Where the
  /// active scorer cannot (not Vulkan, no shaderFloat64, a cloud beyond its buffers), and
  /// after a device error, the kept cloud is projected on the host (Projector): the same
  /// image. `frame` and `geometry` must outlive the collect.
  Result<Ticket> start_points(SetupFrame& frame, const ImageGeometry& geometry,
                              const MetricConfig& config);
  Result<FrameScore> collect(Ticket ticket) override;
  /// The active backend's batch; after a device error, the whole batch on the fallback.
  Result<std::vector<FrameScore>> score_batch(std::span<const RangeImage> images,
                                              const MetricConfig& config) override;
  /// The active backend's.
  int max_in_flight() const override;
  /// The backend scoring now (the fallback's after a switch).
  Backend backend() const override;
  std::string device() const override;

  /// score() with where the score came from.
  ScoredFrame score_frame(const RangeImage& image, const MetricConfig& config);
  /// collect() with where the score came from.
  ScoredFrame collect_frame(Ticket ticket);
  /// collect_frame() into `out`, reusing its FrameScore's vectors and its strings (through the
  /// active scorer's collect_into): a caller that keeps one ScoredFrame across frames collects
  /// a steady stream from a host backend without allocating.
  void collect_frame_into(Ticket ticket, ScoredFrame& out);

  /// What the request became and why (for records: "auto: NVIDIA H100 (discrete GPU)").
  const BackendChoice& choice() const { return choice_; }
  /// Whether `request` sends clouds to the device on the active scorer: a Vulkan device with
  /// shaderFloat64, and, for automatic, a hardware GPU (not a CPU device such as lavapipe).
  bool projects_on_device(Projection request) const;
  /// True once frames go to the fallback.
  bool on_fallback() const { return switched_; }
  /// The line that says the scorer switched to the fallback (at creation or after a failure),
  /// the first time it is asked after the switch; nullopt otherwise. For callers that print
  /// one warning per run.
  std::optional<std::string> take_warning();

 private:
  struct Frame {
    uint64_t id = 0;
    RangeImage image;              // kept while a fallback is pending, to rescore it there
    MetricConfig config;
    std::optional<Ticket> ticket;  // in flight on the scorer of `generation`
    uint64_t generation = 0;
    Backend started_on = Backend::cpu;
    ScoredFrame result;            // final when !ticket
    SetupFrame* points = nullptr;  // start_points: the frame whose image collect fills
    const ImageGeometry* geometry = nullptr;  // start_points: what its cloud is projected onto
    bool on_device = false;        // start_points: the device projects it
  };

  FallbackScorer() = default;
  // Starts the frame `image`, or, when null, the frame `kept` (which the scorer keeps anyway).
  Result<Ticket> start_frame(RangeImage kept, const RangeImage* image, const MetricConfig& config);
  // After the device error `error`: makes the fallback the active scorer and says so in
  // `out.warning`; false when there is none or it cannot be made.
  bool fall_back(const Error& error, ScoredFrame& out);
  // Scores a frame at once on the active scorer into `out`, keeping its warning.
  void score_now(const RangeImage& image, const MetricConfig& config, ScoredFrame& out);
  // The score, or error, of a frame on the active scorer.
  ScoredFrame on_active(Result<FrameScore> score) const;
  bool keeps_images() const { return fallback_.has_value(); }
  // Projects a start_points frame's cloud on the host into its image and statistics.
  Status project_on_host(const Frame& f);
  // Scores a failed frame again on the active scorer (its cloud projected on the host first
  // when the device was to project it).
  void rescore(const Frame& f, ScoredFrame& out);
  // Creates the frame record of a start in frames_, or fails when no more may be in flight.
  Result<Frame*> new_frame(const MetricConfig& config);

  std::unique_ptr<Scorer> active_;
  std::optional<Backend> fallback_;  // pending; nullopt once used, or when there is none
  ScorerFactory factory_;
  BackendChoice choice_;
  bool switched_ = false;
  std::optional<std::string> warning_;  // the switch, not yet taken
  SlotRing<Frame> frames_;              // started, in start order (slots reused)
  uint64_t next_id_ = 1;
  uint64_t generation_ = 0;  // bumped when active_ is replaced; older tickets are void
  std::unique_ptr<Projector> projector_;  // made on the first host projection of a cloud
};

}  // namespace lidarq
