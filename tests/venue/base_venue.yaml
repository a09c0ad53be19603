version: 1
name: t
surfaces:
  - type: dome
    name: dome
    center: [0, 0, 0]
    radius_m: 2.5
mirrors:
  - type: sphere
    name: mirror
    center: [0, -2, 0.4]
    radius_m: 0.25
    cap: {axis: [0, 1, 0], half_angle_deg: 90}
projectors:
  - name: proj
    resolution: [1920, 1080]
    pose:
      position: [0, -0.9, 0.4]
      look_at: [0, -2, 0.4]
      up: [0, 0, 1]
    lens:
      type: pinhole
      throw_ratio: 1.8
    mirror: mirror
    brightness: {lumens: 3000}
viewer:
  position: [0, 0, 1.2]
effects: [mirror, inverse_square]
