// Constants, buffer records and the push-constant block shared by the host (C++) and the
// compute shaders (GLSL), so each is defined once. Included from C++ as
// "shader_config.h" and from GLSL through GL_GOOGLE_include_directive (glslangValidator -I).
#ifndef LIDARQ_SHADER_CONFIG_H
#define LIDARQ_SHADER_CONFIG_H

#ifdef __cplusplus
#include <cstdint>
namespace lidarq::shader {
using uint = std::uint32_t;
#define LIDARQ_CONST(type, name, value) inline constexpr type name = value
#else
#define LIDARQ_CONST(type, name, value) const type name = value
#endif

// Largest workgroup any kernel is built with: sizes the shared arrays (2 x 16 B per
// invocation in cell_pairs) well inside lavapipe's 32 KiB and every device's 16 KiB minimum.
LIDARQ_CONST(uint, kMaxWorkgroupSize, 256u);
// Pixels j one cell_pairs workgroup visits for its block of pixels i. It bounds the loop
// trip count of every invocation (lavapipe silently ends loops after 65,535 iterations);
// larger cells get more chunks, that is more workgroups, never longer loops.
LIDARQ_CONST(uint, kPairChunk, 4096u);
// Pixels per segment in cell_pairs_tiled: a tile is kPairTile x kPairTile pairs whose weights
// take 2 kPairTile - 1 divisions and kPairTile loads per lane. 16 took 30% less CPU than 8 on
// lavapipe for hdl64 8x64 despite register spills, and 32 took 18% more than 16
// (bench/RESULTS.md).
LIDARQ_CONST(uint, kPairTile, 16u);
// lavapipe ends a shader invocation's loops after this many iterations in all, every loop of
// the invocation counted together (a nested loop's every trip, and each trip of the loop
// around it). src/vulkan/frame_plan.cpp counts every kernel's iterations against it and
// refuses a frame that needs more, rather than return a truncated sum.
LIDARQ_CONST(uint, kLavapipeLoopBudget, 65535u);
// Cells of more segments than this take cell_pairs: an invocation of cell_pairs_tiled loops
// at most segments + 2 times (128 x 1024 pixels at most), well inside kLavapipeLoopBudget.
LIDARQ_CONST(uint, kTiledMaxSegments, 16384u);
// Cells of at most this many pixels take the one-invocation-per-cell stats and finish passes
// (cell_stats_lanes, cell_finish_lanes). cell_stats_lanes walks the cell's pixels in two flat
// loops (not rows x columns, whose outer trips would count too): 2 x (this + 1) iterations,
// inside kLavapipeLoopBudget whatever the cell's shape.
LIDARQ_CONST(uint, kLaneMaxPixels, 16384u);
// The band of valid ranges and intensities (include/lidarq/range_image.hpp, kMinRange,
// kMaxRange, kMaxIntensity; frame_plan.cpp checks they agree).
LIDARQ_CONST(float, kMinValidRange, 1e-3f);
LIDARQ_CONST(float, kMaxValidRange, 1e5f);
LIDARQ_CONST(float, kMaxValidIntensity, 1e30f);
// Frames one submission scores at most (score_batch splits longer batches).
LIDARQ_CONST(uint, kMaxBatchFrames, 64u);

// Descriptor bindings of set 0, the same for every kernel.
LIDARQ_CONST(uint, kBindingInputs, 0u);    // float[]: ranges, intensities, row angles
LIDARQ_CONST(uint, kBindingStats, 1u);     // CellStats[]
LIDARQ_CONST(uint, kBindingPartials, 2u);  // vec2[]: (sum w z_i z_j, sum w) per workgroup
LIDARQ_CONST(uint, kBindingResults, 3u);   // CellResult[] of every frame: read by the host
LIDARQ_CONST(uint, kBindingFrames, 4u);    // FrameResult[] per frame: read by the host
LIDARQ_CONST(uint, kBindingCount, 5u);        // storage buffers: bindings 0 .. kBindingCount - 1
// The inputs buffer again, as a uniform texel buffer of R32_SFLOAT (a buffer view over its
// first maxTexelBufferElements floats): what the lane and tiled kernels read it through when
// kSpecTexelInputs is set. On lavapipe a storage-buffer load whose index differs between lanes
// is a loop over the lanes with a branch and a bounds check each; a texel fetch is one gather
// (the pair kernel spent a third of its time in its segment loads).
LIDARQ_CONST(uint, kBindingInputTexels, 5u);
// The same floats as R32G32B32A32_SFLOAT texels, four a fetch: how cell_pairs_tiled loads a
// segment where every segment starts on a multiple of four floats (kInputsQuads).
LIDARQ_CONST(uint, kBindingInputQuads, 6u);

// Specialization constant ids.
LIDARQ_CONST(uint, kSpecWorkgroupSize, 0u);
// How the lane and tiled kernels read the inputs: one of kInputs* below.
LIDARQ_CONST(uint, kSpecTexelInputs, 1u);
LIDARQ_CONST(uint, kInputsStorage, 0u);  // the storage buffer
LIDARQ_CONST(uint, kInputsTexels, 1u);   // kBindingInputTexels (the view holds every input)
// kBindingInputTexels, and cell_pairs_tiled's segments through kBindingInputQuads (image and
// cell widths multiples of 4 and of kPairTile: no segment reads past its cell).
LIDARQ_CONST(uint, kInputsQuads, 2u);

// FrameConstants::weights and ::empty_cells values (lidarq::Weights, lidarq::EmptyCells).
LIDARQ_CONST(uint, kWeightsInverseSquare, 0u);
LIDARQ_CONST(uint, kWeightsUniform, 1u);
LIDARQ_CONST(uint, kEmptySkip, 0u);
LIDARQ_CONST(uint, kEmptyZero, 1u);
LIDARQ_CONST(uint, kIntensityPaper, 0u);
LIDARQ_CONST(uint, kIntensityDirectional, 1u);

// What cell_stats learns about a cell (device only).
// The mean is kept as two floats, z = (r - mean_range) - mean_correction: r - mean_range is
// exact for ranges near the mean, so z keeps float precision of its own rather than of r.
struct CellStats {
  float mean_range;
  float mean_correction;
  float sum_z2;  // sum of squared centred ranges
  float mean_intensity;
  uint n;
  uint all_equal;
};

// One cell as the host reads it back.
struct CellResult {
  float moran;  // NaN for an empty cell
  float multiplier;
  float mean_intensity;  // NaN for an empty cell
  uint n;
};

// A frame as frame_score leaves it, one per frame of the submission.
struct FrameResult {
  float score;  // NaN when no cell is occupied or a contribution is not finite
  uint cells_occupied;
  uint non_finite;  // cells whose contribution is NaN or infinite
  uint pad;
};

// The push constants of every kernel: they all describe the same frames, so one block serves
// all of them. A batch of B frames of one geometry is scored as one image of B x rows rows
// (cells never straddle two frames, rows being a multiple of the cell height) (GLSL twin: `layout(push_constant) uniform Push { FrameConstants pc; }` in
// common.glsl). Scalars only, so C++ and std430 lay it out alike.
struct FrameConstants {
  uint image_cols;        // N
  uint grid_cols;         // H
  uint cells;             // V * H * frames: every cell of the submission
  uint frame_cells;       // V * H: cells of one frame
  uint cell_rows;         // a
  uint cell_cols;         // b
  uint cell_pixels;       // a * b
  uint pair_blocks;       // cell_pairs: workgroups of pixels i per cell; tiled: segment pairs
  uint pair_chunks;       // cell_pairs: chunks of kPairChunk pixels j per cell; tiled: 1
  uint segments;          // cell_pairs_tiled: segments of kPairTile pixels per cell
  uint segments_per_row;  // cell_pairs_tiled: ceil(b / kPairTile)
  uint band_groups;       // cell_pairs_tiled: workgroups of cells per row band
  uint intensity_offset;  // where the intensities start in the inputs buffer
  uint angle_offset;      // where the row elevations start (degrees, minus the cell top row's)
  uint weights;           // kWeights*
  uint empty_cells;       // kEmpty*
  uint intensity_mode;    // kIntensity*
  uint use_gamma;         // 0: K = 1
  float gamma_ref;
  float k;
  float delta_az;  // degrees per column
};

// The device projection (project_*.comp, src/vulkan/point_projection.cpp): its own
// descriptor set, one invocation per point (or pixel) in workgroups of this size: the most
// every device takes (maxComputeWorkGroupInvocations >= 128); on lavapipe 64 cost 1.8x the
// time of 256 in the image pass (a cost per workgroup).
LIDARQ_CONST(uint, kProjectWorkgroupSize, 128u);
LIDARQ_CONST(uint, kProjBindingPoints, 0u);    // float[]: x[n], y[n], z[n], intensity[n]
LIDARQ_CONST(uint, kProjBindingCodes, 1u);     // int[n]: pixel, or kCode* below
LIDARQ_CONST(uint, kProjBindingRanges, 2u);    // uint[n]: the bits of each point's float range
LIDARQ_CONST(uint, kProjBindingBest, 3u);      // uint[pixels]: least range bits (atomicMin)
LIDARQ_CONST(uint, kProjBindingWinner, 4u);    // uint[pixels]: least point index at that range
LIDARQ_CONST(uint, kProjBindingImage, 5u);     // float[2 pixels]: ranges, then intensities
LIDARQ_CONST(uint, kProjBindingFeedback, 6u);  // uint[]: kFeedback* counters, then unsure points
LIDARQ_CONST(uint, kProjBindingResolved, 7u);  // uvec4[]: (point, code, range bits, 0) from the host
LIDARQ_CONST(uint, kProjBindingEdges, 8u);     // double[]: beam-table row edges, decreasing
LIDARQ_CONST(uint, kProjBindingCount, 9u);
// Point codes besides a pixel index (the host's kOutOfFov and kInvalid, and one for a point
// the host decides).
LIDARQ_CONST(int, kCodeOutOfFov, -1);
LIDARQ_CONST(int, kCodeInvalid, -2);
LIDARQ_CONST(int, kCodeUnsure, -3);
// The feedback buffer's counters; the unsure points' indices follow them.
LIDARQ_CONST(uint, kFeedbackUnsure, 0u);
LIDARQ_CONST(uint, kFeedbackUsed, 1u);
LIDARQ_CONST(uint, kFeedbackOutOfFov, 2u);
LIDARQ_CONST(uint, kFeedbackInvalid, 3u);
LIDARQ_CONST(uint, kFeedbackFilled, 4u);
LIDARQ_CONST(uint, kFeedbackHeader, 8u);
// The bound on the device's float angle error (degrees) within which a point is left to the
// host: 4x the worst case of Vulkan's precision rules for the polynomial (shaders/README.md),
// twice the host fast path's kAngleMarginDeg.
#define LIDARQ_DEVICE_ANGLE_MARGIN_DEG 2e-4

#if defined(__cplusplus) || defined(LIDARQ_FLOAT64)
// The push constants of the projection passes (doubles first: std430 and C++ agree).
struct ProjectConstants {
  double el_max, el_min, az_min, az_max;
  double col_scale, col_margin;  // columns per degree; the angle margin in columns
  double row_scale, row_margin;  // rows per degree (uniform rows); the margin in rows
  double margin_deg;             // LIDARQ_DEVICE_ANGLE_MARGIN_DEG
  uint points;
  uint rows;
  uint cols;
  uint full_circle;
  uint row_mode;  // kRowsUniform, kRowsTable (edges), kRowsOne (a one-beam table)
  uint edges;     // entries of the edge table
  uint resolved;  // points the host resolved (project_insert)
  uint has_intensity;
};
#endif
LIDARQ_CONST(uint, kRowsUniform, 0u);
LIDARQ_CONST(uint, kRowsTable, 1u);
LIDARQ_CONST(uint, kRowsOne, 2u);

#ifdef __cplusplus
static_assert(sizeof(FrameConstants) <= 128, "push constants beyond the guaranteed 128 bytes");
static_assert(sizeof(CellResult) == 16 && sizeof(FrameResult) == 16, "std430 mirror");
static_assert(sizeof(CellStats) == 24, "std430 mirror");
static_assert(sizeof(ProjectConstants) == 104, "std430 mirror, within 128 bytes");
}  // namespace lidarq::shader
#endif

#undef LIDARQ_CONST
#endif  // LIDARQ_SHADER_CONFIG_H
