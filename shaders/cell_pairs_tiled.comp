#version 450
// Pass 2, matrix form (shaders/README.md): the O(n^2) sums of cells up to kTiledMaxSegments
// segments. Lanes are the cells of one row band, which share every weight, so a weight is
// computed once per lane for kPairTile^2 pairs and nothing in the inner loop divides, branches
// or loads. A cell's pixels are cut into segments of kPairTile consecutive columns of one row;
// each invocation takes segment pair (s, S-1-s) against every segment t <= s (the strictly
// lower triangle of the cell's weight matrix, plus its diagonal tile), so all invocations do
// S + 1 tiles and their two loops run at most S + 1 times in all. No workgroup reduction: each
// invocation writes its own partial.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#define LIDARQ_SUBGROUP_REDUCE 0
#include "common.glsl"

const uint T = kPairTile;

// One segment of the lane's cell: centred ranges (0 without a return), masks, its row's angle.
struct Segment {
  float z[T];
  float m[T];
  float elevation;
  uint row;  // du
  uint col;  // dv of its first pixel
};

Segment load_segment(uint s, uint row0, uint col0, CellStats st) {
  Segment g;
  g.row = s / pc.segments_per_row;
  g.col = (s % pc.segments_per_row) * T;
  const uint u = row0 + g.row;
  const uint line = u * pc.image_cols + col0;
  [[unroll]] for (uint q = 0u; q < T / 4u; ++q) {
    // Four floats a fetch where the plan allows (kInputsQuads: b a multiple of T).
    const vec4 quad = INPUT_PATH == kInputsQuads
                          ? texelFetch(input_quads, int((line + g.col) / 4u + q))
                          : vec4(0.0);
    [[unroll]] for (uint e = 0u; e < 4u; ++e) {
      const uint k = 4u * q + e;
      const uint dv = g.col + k;
      // Columns past the cell's width (b not a multiple of T) read its last column, masked off.
      const float r = INPUT_PATH == kInputsQuads ? quad[e]
                                                 : input_at(line + min(dv, pc.cell_cols - 1u));
      const bool valid = dv < pc.cell_cols && valid_range(r);
      g.z[k] = valid ? (r - st.mean_range) - st.mean_correction : 0.0;
      g.m[k] = valid ? 1.0 : 0.0;
    }
  }
  g.elevation = input_at(pc.angle_offset + u);
  return g;
}

// (sum_{i in a, j in b} w_ij z_i z_j, sum w_ij m_i m_j). w depends on the column offset only
// within a pair of rows: 2T - 1 values for the T^2 pairs.
vec2 tile(Segment a, Segment b) {
  const float del = a.elevation - b.elevation;
  const float del2 = del * del;
  const bool same_row = a.row == b.row;
  const bool uniform_weights = pc.weights == kWeightsUniform;
  const float base = float(int(b.col) - int(a.col)) - float(T - 1u);
  float w[2u * T - 1u];
  [[unroll]] for (uint k = 0u; k < 2u * T - 1u; ++k) {
    const float dk = base + float(k);
    const float daz = dk * pc.delta_az;
    const bool self = same_row && dk == 0.0;
    w[k] = self ? 0.0 : (uniform_weights ? 1.0 : 1.0 / (daz * daz + del2));
  }
  // Eight independent accumulators (two pixels i, even and odd j): one running sum per i
  // made every add wait for the one before (lavapipe keeps the source's order of float adds),
  // which left the FMA units three quarters idle.
  vec4 num = vec4(0.0), den = vec4(0.0);
  [[unroll]] for (uint i = 0u; i < T; i += 2u) {
    vec4 n = vec4(0.0), d = vec4(0.0);  // (i even j, i odd j, i + 1 even j, i + 1 odd j)
    [[unroll]] for (uint j = 0u; j < T; j += 2u) {
      const vec4 wij = vec4(w[j + (T - 1u) - i], w[j + T - i], w[j + (T - 2u) - i],
                            w[j + (T - 1u) - i]);
      const vec4 bz = vec4(b.z[j], b.z[j + 1u], b.z[j], b.z[j + 1u]);
      const vec4 bm = vec4(b.m[j], b.m[j + 1u], b.m[j], b.m[j + 1u]);
      n = fma(wij, bz, n);
      d = fma(wij, bm, d);
    }
    num = fma(vec4(a.z[i], a.z[i], a.z[i + 1u], a.z[i + 1u]), n, num);
    den = fma(vec4(a.m[i], a.m[i], a.m[i + 1u], a.m[i + 1u]), d, den);
  }
  return vec2((num.x + num.y) + (num.z + num.w), (den.x + den.y) + (den.z + den.w));
}

void main() {
  const uint group = group_index();
  const uint items = pc.pair_blocks;  // segment pairs per cell
  const uint bands = pc.cells / pc.grid_cols;
  if (group >= bands * pc.band_groups * items) return;
  const uint item = group % items;
  const uint rest = group / items;
  const uint band = rest / pc.band_groups;
  const uint column = (rest % pc.band_groups) * WG_SIZE + gl_LocalInvocationID.x;
  // Lanes past the band's last cell compute on that cell and write nothing.
  const uint cell = band * pc.grid_cols + min(column, pc.grid_cols - 1u);
  const CellStats st = stats[cell];
  const uint row0 = (cell / pc.grid_cols) * pc.cell_rows;
  const uint col0 = (cell % pc.grid_cols) * pc.cell_cols;

  // Segments s1 = item and s2 = S - 1 - item (s2 >= s1; equal for the middle of an odd S).
  // Each segment t < s1 is loaded once for both its tiles, so an invocation loads s2 + 2
  // segments, not s1 + s2 + 2 (the loads were a quarter of the kernel's time on lavapipe).
  const uint s1 = item, s2 = pc.segments - 1u - item;
  const Segment a1 = load_segment(s1, row0, col0, st);
  const Segment a2 = load_segment(s2, row0, col0, st);
  vec2 lower1 = vec2(0.0), lower2 = vec2(0.0);
  for (uint t = 0u; t < s1; ++t) {
    const Segment b = load_segment(t, row0, col0, st);
    lower1 += tile(a1, b);
    lower2 += tile(a2, b);
  }
  for (uint t = s1; t < s2; ++t) lower2 += tile(a2, load_segment(t, row0, col0, st));
  // Pairs (i, j) and (j, i) of different segments both stand in the lower triangle.
  vec2 total = 2.0 * lower1 + tile(a1, a1);
  if (s2 > s1) total += 2.0 * lower2 + tile(a2, a2);
  if (column < pc.grid_cols) partials[cell * items + item] = total;
}
