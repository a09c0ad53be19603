# The built-in default venue: P. Bourke's low-cost spherical-mirror dome projection.
# One projector near the middle of a 5 m dome looks horizontally at a convex spherical mirror
# placed near the dome's edge; the mirror reflects the picture up and back over the whole dome.
# World frame: metres, +Z up, the dome's spring line (horizon ring) in the z = 0 plane.
version: 1
name: mirror-dome
description: "5 m dome, one 1920x1080 projector bouncing off a 0.5 m spherical mirror (Bourke)"

surfaces:
  - type: dome
    name: dome
    center: [0.0, 0.0, 0.0]
    radius_m: 2.5
    tilt_deg: 0.0
    elevation_deg: [0.0, 90.0]
    segments: 128

mirrors:
  - type: sphere
    name: mirror
    center: [0.0, -2.0, 0.4]      # near the dome's edge, on the -Y side
    radius_m: 0.25                # a 0.5 m diameter security-mirror hemisphere
    cap:
      axis: [0.0, 1.0, 0.0]       # the hemisphere faces the dome centre (and the projector)
      half_angle_deg: 90.0

projectors:
  - name: proj
    resolution: [1920, 1080]
    pose:
      position: [0.0, -0.9, 0.4]  # 1.1 m in front of the mirror centre, same height: horizontal
      look_at: [0.0, -2.0, 0.4]
      up: [0.0, 0.0, 1.0]
      roll_deg: 0.0
    lens:
      type: pinhole
      throw_ratio: 1.8
      shift: [0.0, 0.3]         # picture moved up: most of it lands on the mirror's upper half
    mirror: mirror
    brightness: {lumens: 3000, gamma: 2.2, vignetting: 0.1}

viewer:
  position: [0.0, 0.5, 1.2]       # a seated audience member's eye, a little forward of centre

content:
  scene: builtin:demo

effects: [mirror, inverse_square, incidence, lens_distortion, vignetting]
