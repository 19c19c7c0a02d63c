// Float tests by bits, shared by the scoring kernels (common.glsl) and the projection
// (projection.glsl).
// Float classes by their bits, not by float compares: lavapipe's min/max drop NaN and its
// compiler may turn !(a <= b) into a > b, both wrong for NaN.
// A return: a positive float within [kMinValidRange, kMaxValidRange]. Positive floats order as
// their bits; a negative one (sign bit set) or a NaN lies above kMaxValidRange's bits.
bool valid_range(float r) {
  const uint bits = floatBitsToUint(r);
  return bits >= floatBitsToUint(kMinValidRange) && bits <= floatBitsToUint(kMaxValidRange);
}
// An intensity a cell's mean may use: |g| <= kMaxValidIntensity (not NaN, not infinite).
bool valid_intensity(float g) {
  return (floatBitsToUint(g) & 0x7fffffffu) <= floatBitsToUint(kMaxValidIntensity);
}
bool is_nan(float x) { return (floatBitsToUint(x) & 0x7fffffffu) > 0x7f800000u; }
bool is_finite(float x) { return (floatBitsToUint(x) & 0x7fffffffu) < 0x7f800000u; }
