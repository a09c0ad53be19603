// Cone (tile of the map) against cap (primitive) overlap, and an ordered workgroup compaction.
// numpy twin: toolkit/raster/binning.py (tile_cones, cone_cap_overlap).
// Tile record (2 vec4): (axis, half-angle; < 0 for a tile without valid pixels), (max pixel angle, 0, 0, 0).
// The margin grows with the primitive's line width: pixel_angle * (width / 2 + 3.5).
bool vs_cone_cap_overlap(vec4 t0, vec4 t1, vec4 cap, vec4 q5) {
    if (t0.w < 0.0) return false;
    float total = t0.w + q5.x + t1.x * (0.5 * q5.y + 3.5);
    if (total >= 3.14159265) return true;
    return dot(t0.xyz, cap.xyz) >= cos(total) - 1e-6;
}
