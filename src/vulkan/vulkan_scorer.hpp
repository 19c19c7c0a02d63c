#pragma once
// The Vulkan scorer: the metric on any Vulkan 1.1 device, lavapipe included. This header uses
// only the public API, so tests and benchmarks can include it for the extra accessors.

#include <cstdint>
#include <memory>
#include <optional>

#include "lidarq/devices.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/scorer.hpp"

namespace lidarq {

/// Knobs for tests and benchmarks; the defaults are what the library uses.
struct VulkanTuning {
  /// Use the shared-memory reductions even where subgroup arithmetic is available.
  bool force_shared_reduction = false;
  /// Stage host buffers through transfers even where device memory is host-visible.
  bool force_staging = false;
  /// Use the workgroup-per-cell kernels (cell_stats, cell_pairs, cell_finish) even where the
  /// lane-per-cell ones and the tiled matrix form (cell_pairs_tiled) apply: the fallback for
  /// huge cells, kept tested and measurable.
  bool force_workgroup_kernels = false;
  /// Read the inputs through the storage buffer even where the texel view covers them (the
  /// path of frames beyond maxTexelBufferElements), kept tested.
  bool force_storage_inputs = false;
};

/// Bytes one submission moved between host and device memory.
struct TransferBytes {
  uint64_t upload = 0;    // ranges, intensities and row angles; or points, host-decided points and row angles
  uint64_t readback = 0;  // per-cell and per-frame results
};

/// A Scorer on one Vulkan device, with what a benchmark wants to read after a frame.
class VulkanScorer : public Scorer {
 public:
  /// The chosen device's description.
  virtual const DeviceInfo& device_info() const = 0;
  /// GPU time of the last submission (score(), or one chunk of score_batch()) from timestamp
  /// queries; nullopt without them. With two frames in flight the second's span can include
  /// time the device spent finishing the first.
  virtual std::optional<double> last_device_time_ms() const = 0;
  /// What the last submission uploaded and read back.
  virtual TransferBytes last_transfer_bytes() const = 0;
  /// Milliseconds spent creating compute pipelines so far (they are made on first use).
  virtual double pipeline_creation_ms() const = 0;
  /// Records, submits and waits for one dispatch of a kernel that does nothing: the wall-clock
  /// milliseconds of that round trip (the fixed cost every submission pays).
  virtual Result<double> empty_submission_ms() = 0;
  /// True when the kernels reduce with subgroup arithmetic (else shared memory only).
  virtual bool uses_subgroups() const = 0;
  /// start() for a point cloud projected on the device (point_projection.hpp): the points
  /// are uploaded, the image is built and scored there and never exists on the host; it is
  /// the image lidarq::Projector makes, pixel for pixel. Rows from elevation only. Fails
  /// with Errc::unsupported where the device cannot (no shaderFloat64, a cloud beyond its
  /// buffers): project on the host then. Waits for the device's classification of the points
  /// (one short round trip) before it returns. With `read_back_image` the image is also
  /// copied back after scoring, for last_projected_image.
  virtual Result<Ticket> start_points(const PointCloud& cloud, const ImageGeometry& geometry,
                                      const MetricConfig& config,
                                      bool read_back_image = false) = 0;
  /// The image of the start_points frame collect() returned last, when it was started with
  /// read_back_image, into `out` (its vectors reused; `geometry` the frame's); valid until the
  /// next start. For the records' trouble map: the host reads the image, never builds it.
  virtual Status last_projected_image(const ImageGeometry& geometry, RangeImage& out) const = 0;
  /// The projection statistics of the frame collect() returned last, if start_points began it.
  virtual std::optional<ProjectionStats> last_projection_stats() const = 0;
  /// The device projection alone, its image read back: for tests and benchmarks.
  virtual Result<RangeImage> project_on_device(const PointCloud& cloud,
                                               const ImageGeometry& geometry,
                                               ProjectionStats* stats = nullptr) = 0;
  /// Device buffers allocated so far: constant once frames stop growing.
  virtual int buffer_allocations() const = 0;
};

/// Builds a Vulkan scorer on the device ScorerOptions selects (devices.hpp).
Result<std::unique_ptr<Scorer>> make_vulkan_scorer(const ScorerOptions& options);
/// The same with tuning, returning the concrete interface.
Result<std::unique_ptr<VulkanScorer>> make_vulkan_scorer(const ScorerOptions& options,
                                                         const VulkanTuning& tuning);

}  // namespace lidarq
