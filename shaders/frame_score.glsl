// Pass 4, a single workgroup: the frame score from every cell's contribution (the device
// counterpart of lidarq::finish_frame). Each invocation visits cells / WG_SIZE cells.
#include "common.glsl"

// lidarq::combine: how a cell's I and K make its contribution.
float combine(float moran, float multiplier) {
  switch (pc.intensity_mode) {
    default:  // kIntensityPaper
      return multiplier * moran;
  }
}

void main() {
  uint lid = gl_LocalInvocationID.x;
  vec4 sums = vec4(0.0);  // sum of contributions, occupied cells, non-finite contributions
  for (uint c = lid; c < pc.cells; c += WG_SIZE) {
    CellResult r = cells[c];
    if (r.n == 0u) continue;
    float v = combine(r.moran, r.multiplier);
    bool finite = !isnan(v) && !isinf(v);
    sums += vec4(finite ? v : 0.0, 1.0, finite ? 0.0 : 1.0, 0.0);
  }
  sums = wg_sum(sums);

  if (lid == 0u) {
    FrameResult f;
    f.cells_occupied = uint(sums.y);
    f.non_finite = uint(sums.z);
    float denominator = pc.empty_cells == kEmptyZero ? float(pc.cells) : sums.y;
    f.score = (sums.y > 0.0 && sums.z == 0.0) ? sums.x / denominator : quiet_nan();
    f.pad = 0u;
    frame = f;
  }
}
