# A 180 deg cylindrical panorama screen (8 m diameter, 2.5 m high) filled by an array of four
# projectors at the centre, each yawed 45 deg from its neighbour with ~10 deg of overlap.
version: 1
name: panorama
description: "180 deg cylindrical screen, r = 4 m, four 1920x1200 projectors in an array"

surfaces:
  - type: cylinder
    name: screen
    center: [0.0, 0.0, 0.2]       # centre of the base circle; the screen spans z = 0.2 .. 2.7
    radius_m: 4.0
    height_m: 2.5
    arc_deg: [-90.0, 90.0]        # azimuth 0 = +Y (straight ahead), counter-clockwise about +Z
    inside: true

projectors:
  - name: p1
    resolution: [1920, 1200]
    pose: {position: [0.0, 0.0, 1.45], yaw_deg: 67.5, pitch_deg: 0.0}
    lens: {type: pinhole, fov_deg: 55.0}
  - name: p2
    resolution: [1920, 1200]
    pose: {position: [0.0, 0.0, 1.45], yaw_deg: 22.5, pitch_deg: 0.0}
    lens: {type: pinhole, fov_deg: 55.0}
  - name: p3
    resolution: [1920, 1200]
    pose: {position: [0.0, 0.0, 1.45], yaw_deg: -22.5, pitch_deg: 0.0}
    lens: {type: pinhole, fov_deg: 55.0}
  - name: p4
    resolution: [1920, 1200]
    pose: {position: [0.0, 0.0, 1.45], yaw_deg: -67.5, pitch_deg: 0.0}
    lens: {type: pinhole, fov_deg: 55.0}

viewer:
  position: [0.0, -0.5, 1.2]

content:
  scene: builtin:demo

effects: [inverse_square, incidence, blend, vignetting]
blend: {gamma: 2.2, falloff: 0.1}
