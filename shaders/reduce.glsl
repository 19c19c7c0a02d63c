// Workgroup reductions that return the total to every invocation. With
// LIDARQ_SUBGROUP_REDUCE each subgroup reduces in registers (subgroupAdd/Max) and one value per
// subgroup goes through shared memory; otherwise a shared-memory tree halves the workgroup
// each step (WG_SIZE is a power of two). Call from uniform control flow only.

shared vec4 red_shared[WG_SIZE];

#if LIDARQ_SUBGROUP_REDUCE
#define LIDARQ_WG_REDUCE(NAME, OP, SUBGROUP_OP, IDENTITY)                             \
  vec4 NAME(vec4 v) {                                                                 \
    v = SUBGROUP_OP(v);                                                               \
    if (subgroupElect()) red_shared[gl_SubgroupID] = v;                               \
    barrier();                                                                        \
    if (gl_SubgroupID == 0u) {                                                        \
      vec4 t = IDENTITY;                                                              \
      for (uint s = gl_SubgroupInvocationID; s < gl_NumSubgroups; s += gl_SubgroupSize) \
        t = OP(t, red_shared[s]);                                                     \
      t = SUBGROUP_OP(t);                                                             \
      if (subgroupElect()) red_shared[0] = t;                                         \
    }                                                                                 \
    barrier();                                                                        \
    vec4 total = red_shared[0];                                                       \
    barrier();                                                                        \
    return total;                                                                     \
  }
#else
#define LIDARQ_WG_REDUCE(NAME, OP, SUBGROUP_OP, IDENTITY)                \
  vec4 NAME(vec4 v) {                                                    \
    uint lid = gl_LocalInvocationID.x;                                   \
    red_shared[lid] = v;                                                 \
    barrier();                                                           \
    for (uint s = WG_SIZE / 2u; s > 0u; s >>= 1u) {                      \
      if (lid < s) red_shared[lid] = OP(red_shared[lid], red_shared[lid + s]); \
      barrier();                                                         \
    }                                                                    \
    vec4 total = red_shared[0];                                          \
    barrier();                                                           \
    return total;                                                        \
  }
#endif

vec4 op_add(vec4 a, vec4 b) { return a + b; }
LIDARQ_WG_REDUCE(wg_sum, op_add, subgroupAdd, vec4(0.0))
LIDARQ_WG_REDUCE(wg_max, max, subgroupMax, vec4(-kFloatMax))
