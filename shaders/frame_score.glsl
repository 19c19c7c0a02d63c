// Pass 4, one workgroup per frame of the submission: the frame score from every cell's
// contribution (the device counterpart of lidarq::finish_frame). Each invocation visits
// frame_cells / WG_SIZE cells.
#include "common.glsl"

// lidarq::combine: how a cell's I and K make its contribution.
float combine(float moran, float multiplier) {
  switch (pc.intensity_mode) {
    case kIntensityDirectional:  // a dim cell always moves toward anomalous
      return moran >= 0.0 ? moran / multiplier : multiplier * moran;
    default:  // kIntensityPaper
      return multiplier * moran;
  }
}

void main() {
  uint f = group_index();
  if (f * pc.frame_cells >= pc.cells) return;  // the whole workgroup leaves together
  uint lid = gl_LocalInvocationID.x;
  vec4 sums = vec4(0.0);  // sum of contributions, occupied cells, non-finite contributions
  for (uint c = lid; c < pc.frame_cells; c += WG_SIZE) {
    CellResult r = cells[f * pc.frame_cells + c];
    if (r.n == 0u) continue;
    float v = combine(r.moran, r.multiplier);
    bool finite = is_finite(v);
    sums += vec4(finite ? v : 0.0, 1.0, finite ? 0.0 : 1.0, 0.0);
  }
  sums = wg_sum(sums);

  if (lid == 0u) {
    FrameResult result;
    result.cells_occupied = uint(sums.y);
    result.non_finite = uint(sums.z);
    float denominator = pc.empty_cells == kEmptyZero ? float(pc.frame_cells) : sums.y;
    result.score = (sums.y > 0.0 && sums.z == 0.0) ? sums.x / denominator : quiet_nan();
    result.pad = 0u;
    frames[f] = result;
  }
}
