// Cone (a tile of the map) against cap (a primitive's bounding cap) overlap.
// numpy twin: toolkit/raster/binning.py (cone_cap_overlap).
// Tile record (2 vec4): (axis, half-angle g incl. the ramp margin; g < 0: no valid pixel), (cos g, sin g, 0, 0).
// Primitive binning record (vec4): (cos b, sin b, b, 0), b = cap angle incl. the line-width margin;
// the cap axis is the primitive record's q0.xyz.
bool vs_cone_cap_overlap(vec4 t0, vec4 t1, vec3 cap_axis, vec4 pb) {
    if (t0.w < 0.0) return false;
    if (t0.w + pb.z >= 3.14159265) return true;
    return dot(t0.xyz, cap_axis) >= t1.x * pb.x - t1.y * pb.y - 1e-6;  // cos(g + b)
}

// Can the cone meet triangle p's region (numpy twin: binning.cone_edge_overlap)? False when the whole
// cone lies outside one edge's half-space G . n >= 0 (unit n): n . axis < -sin g. The cone's half-angle
// holds the ramp margin, so no pixel of the tile can get a non-zero mask. Only for g < pi / 2.
bool vs_cone_edges_overlap(vec4 t0, vec4 t1, vec3 n1, vec3 n2, vec3 n3) {
    if (t0.w >= 1.5) return true;
    float lim = -t1.y - 1e-6;
    return dot(t0.xyz, n1) >= lim && dot(t0.xyz, n2) >= lim && dot(t0.xyz, n3) >= lim;
}
