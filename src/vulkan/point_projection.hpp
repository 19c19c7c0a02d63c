#pragma once
// The projection on the device (shaders/README.md, "Projection"): the points are uploaded
// once, a shader decides where each lands and keeps the nearest return of each pixel, and the
// image never exists on the host. Identical to lidarq::Projector pixel for pixel: the shader
// leaves the points within its error bound of a pixel edge (and the rare range near a float
// rounding boundary) to the host, which decides them by the definition between two
// submissions. Needs shaderFloat64 (ranges and pixel coordinates are double, as the host's);
// rows from elevation only (ring rows are projected on the host).

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <vector>

#include "lidarq/point_cloud.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/result.hpp"
#include "shader_config.h"
#include "vulkan/buffer.hpp"
#include "vulkan/handles.hpp"

namespace lidarq::vk {

/// Whether the device projection can take this cloud on `device`: an unsupported error saying
/// why not (no shaderFloat64, a buffer beyond the device's limit), else ok.
Status check_device_projection(const PointCloud& cloud, const ImageGeometry& geometry,
                               const DeviceInfo& device);

class DeviceProjection {
 public:
  /// The kernels and `slots` sets of buffers (one per submission in flight) on `device`,
  /// which must have shaderFloat64 enabled and outlive this.
  static Result<DeviceProjection> create(const Device& device, int slots, bool force_staging);

  /// Step one of a frame in `slot`: uploads the points, classifies them on the device
  /// (waiting for it), decides the unsure ones on the host by the definition and leaves them
  /// for step two. `cloud` and `geometry` must pass check_device_projection.
  Status classify(int slot, const PointCloud& cloud, const ImageGeometry& geometry,
                  int& allocations);
  /// Step two, recorded into `cmd` after classify(): inserts the host's points, picks each
  /// pixel's winner and writes the image (ranges, then intensities) into image_buffer(slot),
  /// ending with its writes visible to transfers and compute shaders.
  void record_image(int slot, VkCommandBuffer cmd) const;
  /// Records the copy of the image into `dst` (at offset 0) after record_image.
  void record_copy_image(int slot, VkCommandBuffer cmd, VkBuffer dst) const;
  /// Grows the slot's host-readable copy of the image to `pixels` (before record_readback).
  Status reserve_readback(int slot, std::size_t pixels, int& allocations);
  /// Records the copy of the image into the slot's host-readable buffer, after record_image,
  /// ending with it visible to the host: for callers that need the image after scoring.
  void record_readback(int slot, VkCommandBuffer cmd) const;
  /// The image record_readback copied, once its submission has finished, into `out`
  /// (reusing its vectors).
  Status read_image(int slot, const ImageGeometry& geometry, RangeImage& out) const;
  /// Projects into `out` on the device (both steps, then a read-back): for tests and
  /// benchmarks that compare the device's image with the host's.
  Status project(int slot, const PointCloud& cloud, const ImageGeometry& geometry,
                 RangeImage& out, int& allocations);

  /// The statistics of the slot's frame, once its step two has finished.
  ProjectionStats stats(int slot) const;
  /// Points of the slot's frame the host decided.
  uint32_t host_points(int slot) const { return slots_[static_cast<std::size_t>(slot)].unsure; }
  /// Bytes the slot's frame uploaded: the points, the host's decisions and the edge table.
  uint64_t upload_bytes(int slot) const;

 private:
  struct Slot {
    HostBuffer points;       // x, y, z, intensity
    Buffer codes, ranges;    // per point (device only)
    Buffer best, winner;     // per pixel (device only)
    Buffer image;            // 2 x pixels floats (device only)
    Buffer feedback;         // counters and unsure indices (host-visible)
    Buffer resolved;         // the host's decisions (host-visible)
    Buffer edges;            // the beam table's edges (host-visible)
    HostBuffer readback;     // project()'s copy of the image
    VkDescriptorSet set = VK_NULL_HANDLE;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    Fence fence;
    bool stale = true;
    shader::ProjectConstants constants{};
    uint32_t unsure = 0;
    uint64_t uploaded = 0;
    ProjectionStats host_counts;  // the host-decided points' share of the statistics
  };

  DeviceProjection() = default;
  Status reserve(Slot& s, std::size_t points, std::size_t pixels, std::size_t edges,
                 int& allocations);
  Status submit_and_wait(Slot& s) const;
  void dispatch(VkCommandBuffer cmd, int kernel, const Slot& s, uint64_t invocations) const;

  const Device* device_ = nullptr;
  bool force_staging_ = false;
  DescriptorSetLayout set_layout_;
  PipelineLayout layout_;
  std::array<ShaderModule, 4> modules_;
  std::array<Pipeline, 4> pipelines_;
  DescriptorPool descriptors_;
  CommandPool commands_;
  std::vector<Slot> slots_;
};

}  // namespace lidarq::vk
