#version 450
#extension GL_GOOGLE_include_directive : require
// Projection pass 1, one invocation per point: where the point lands, decided in float angles
// (the host fast path's polynomial) and double pixel coordinates. A point within
// pc.margin_deg of a pixel edge, a field-of-view edge or the seam, or whose range lies near a
// float rounding boundary, is not decided here: its index goes to the feedback list and the
// host computes it by the definition (project_insert adds it). Every other point's range
// bits go into its pixel by atomicMin: positive floats order as their bits.
#include "projection.glsl"

const float kHalfPi = 1.5707963267948966;
const float kPi = 3.141592653589793;
const double kDeg = 57.29577951308232lf;

shared uint group_counts[3];  // used, out of the field, invalid

// atan2(y, x) from a = min/max in [0, 1] and atan(a) ~ a P(a^2) (fast_projection.cpp's fit).
float atan2_poly(float y, float x) {
  const float ax = abs(x), ay = abs(y);
  const float a = min(ax, ay) / max(ax, ay);
  const float s = a * a;
  float p = -0.004052795524122216;
  p = p * s + 0.0218552457813304;
  p = p * s - 0.055898737390221526;
  p = p * s + 0.0964095825133449;
  p = p * s - 0.13908011007224985;
  p = p * s + 0.19946401964626123;
  p = p * s - 0.3332984067882241;
  p = p * s + 0.999999327698359;
  float t = p * a;
  if (ay > ax) t = kHalfPi - t;
  if (x < 0.0) t = kPi - t;
  return (floatBitsToUint(y) & 0x80000000u) != 0u ? -t : t;  // signbit, as the host
}

// Whether floor(t) is certain, t being within `margin` of the exact coordinate.
bool clear_of_edge(double t, double margin) {
  const double f = t - floor(t);
  return f > margin && f < 1.0lf - margin;
}

// Whether float(r) is certain: r (the device's double sqrt, a few ulps of double from the
// host's) lies far from the midpoints between rf and its float neighbours.
bool range_certain(double r, float rf) {
  const uint bits = floatBitsToUint(rf);
  const double lo = double(uintBitsToFloat(bits - 1u)), hi = double(uintBitsToFloat(bits + 1u));
  const double slack = r * 1e-12lf;
  return abs(r - (lo + double(rf)) * 0.5lf) > slack && abs(r - (hi + double(rf)) * 0.5lf) > slack;
}

// The row of elevation el (degrees): >= 0, kCodeOutOfFov, or kCodeUnsure.
int row_of(double el) {
  const double m = pc.margin_deg;
  if (el > pc.el_max + m || el < pc.el_min - m) return kCodeOutOfFov;
  if (!(el < pc.el_max - m && el > pc.el_min + m)) return kCodeUnsure;
  if (pc.row_mode == kRowsOne) return 0;
  if (pc.row_mode == kRowsUniform) {
    const double s = (pc.el_max - el) * pc.row_scale;
    if (!clear_of_edge(s, pc.row_margin)) return kCodeUnsure;
    return min(int(s), int(pc.rows) - 1);
  }
  // Rows count down from the top: the row is the number of edges (decreasing) above el.
  uint lo = 0u, hi = pc.edges;
  while (lo < hi) {
    const uint mid = (lo + hi) / 2u;
    if (edges[mid] > el) lo = mid + 1u;
    else hi = mid;
  }
  if ((lo < pc.edges && abs(edges[lo] - el) <= m) || (lo > 0u && abs(edges[lo - 1u] - el) <= m))
    return kCodeUnsure;
  return int(lo);
}

// The column of azimuth az (degrees): >= 0, kCodeOutOfFov, or kCodeUnsure (also for NaN).
int col_of(double az) {
  if (pc.full_circle != 0u) {
    if (az < pc.az_min) az += 360.0lf;
    else if (az > pc.az_max) az -= 360.0lf;
  }
  const double t = (pc.az_max - az) * pc.col_scale;
  if (t > pc.col_margin && t < double(pc.cols) - pc.col_margin) {
    if (!clear_of_edge(t, pc.col_margin)) return kCodeUnsure;
    return int(t);
  }
  if (pc.full_circle == 0u && (t < -pc.col_margin || t > double(pc.cols) + pc.col_margin))
    return kCodeOutOfFov;
  return kCodeUnsure;
}

// Where point i lands: a pixel, or a kCode*.
int classify(uint i, out float rf) {
  const uint n = pc.points;
  const float x = points[i], y = points[n + i], z = points[2u * n + i];
  const double dx = double(x), dy = double(y), dz = double(z);
  precise const double r2 = dx * dx + dy * dy + dz * dz;
  const double r = sqrt(r2);
  rf = float(r);
  const uint bits = floatBitsToUint(rf);
  // NaN and infinity, and ranges far outside the band of returns (a zero point), are invalid
  // whatever the rounding.
  if ((bits & 0x7fffffffu) >= 0x7f800000u) return kCodeInvalid;
  if (rf < 0.5 * kMinValidRange || rf > 2.0 * kMaxValidRange) return kCodeInvalid;
  if (!range_certain(r, rf)) return kCodeUnsure;
  if (!valid_range(rf)) return kCodeInvalid;
  if (x == 0.0 && y == 0.0) return kCodeUnsure;  // on the z axis: atan2(0, 0)
  const double el = double(atan2_poly(z, sqrt(x * x + y * y))) * kDeg;
  const int u = row_of(el);
  if (u == kCodeOutOfFov) return kCodeOutOfFov;
  const int v = col_of(double(atan2_poly(y, x)) * kDeg);
  if (v == kCodeOutOfFov) return kCodeOutOfFov;
  if (u == kCodeUnsure || v == kCodeUnsure) return kCodeUnsure;
  return u * int(pc.cols) + v;
}

void main() {
  if (gl_LocalInvocationID.x < 3u) group_counts[gl_LocalInvocationID.x] = 0u;
  barrier();
  const uint i = invocation_index();
  if (i < pc.points) {
    float rf;
    const int code = classify(i, rf);
    codes[i] = code;
    if (code >= 0) {
      point_range[i] = floatBitsToUint(rf);
      atomicMin(best[code], floatBitsToUint(rf));
      atomicAdd(group_counts[0], 1u);
    } else if (code == kCodeUnsure) {
      const uint slot = atomicAdd(feedback[kFeedbackUnsure], 1u);
      feedback[kFeedbackHeader + slot] = i;
    } else {
      atomicAdd(group_counts[code == kCodeOutOfFov ? 1 : 2], 1u);
    }
  }
  barrier();
  if (gl_LocalInvocationID.x == 0u) {
    if (group_counts[0] != 0u) atomicAdd(feedback[kFeedbackUsed], group_counts[0]);
    if (group_counts[1] != 0u) atomicAdd(feedback[kFeedbackOutOfFov], group_counts[1]);
    if (group_counts[2] != 0u) atomicAdd(feedback[kFeedbackInvalid], group_counts[2]);
  }
}
