#version 430
// Coarse binning: one workgroup per coarse tile walks all primitives (in their front-to-back order)
// and appends the overlapping ones, order preserved, to the tile's list.
#include "raster/binning.glsl"
#define NT 256
#define PRIM_NQ 16
layout(local_size_x = NT) in;
layout(std430, binding = 2) readonly buffer Prims { vec4 prim[]; };
layout(std430, binding = 4) readonly buffer Coarse { vec4 ctile[]; };
layout(std430, binding = 5) writeonly buffer Lists { int lists[]; };
layout(std430, binding = 6) writeonly buffer Counts { int counts[]; };
uniform int n_prims;
uniform int capacity;
shared uint s_scan[NT];

void main() {
    int ct = int(gl_WorkGroupID.x);
    uint lid = gl_LocalInvocationIndex;
    vec4 t0 = ctile[2 * ct], t1 = ctile[2 * ct + 1];
    int count = 0;
    for (int base = 0; base < n_prims; base += NT) {
        int p = base + int(lid);
        uint flag = 0u;
        if (p < n_prims && vs_cone_cap_overlap(t0, t1, prim[p * PRIM_NQ], prim[p * PRIM_NQ + 5])) flag = 1u;
        s_scan[lid] = flag;
        barrier();
        for (uint off = 1u; off < uint(NT); off <<= 1) {
            uint v = s_scan[lid];
            if (lid >= off) v += s_scan[lid - off];
            barrier();
            s_scan[lid] = v;
            barrier();
        }
        uint incl = s_scan[lid];
        uint total = s_scan[NT - 1];
        if (flag == 1u) lists[ct * capacity + count + int(incl) - 1] = p;
        count += int(total);
        barrier();
    }
    if (lid == 0u) counts[ct] = count;
}
