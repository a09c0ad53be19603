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
