# Projection mapping: three overlapping projectors on a small room / facade mesh (a back wall
# with two pillars, a floor with a plinth). The mesh file is in centimetres with +Y up.
version: 1
name: room-mapping
description: "3 overlapping 1920x1080 projectors on an 8 m wall with pillars and a plinth"

surfaces:
  - type: mesh
    name: room
    file: meshes/room.obj
    unit: cm
    up_axis: "+Y"

projectors:
  - name: left
    resolution: [1920, 1080]
    pose:
      position: [-2.5, -3.0, 2.4]
      look_at: [-2.5, 3.0, 1.25]
      up: [0.0, 0.0, 1.0]
    lens:
      type: pinhole
      throw_ratio: 1.5
      distortion: {model: opencv, k: [-0.02, 0.004], p: [0.0005, -0.0003]}
    brightness: {lumens: 6000}
  - name: centre
    resolution: [1920, 1080]
    pose:
      position: [0.0, -3.0, 2.4]
      yaw_deg: 0.0                # looks along +Y ...
      pitch_deg: -10.85           # ... tilted down to the wall's middle height
      roll_deg: 0.0
    lens:
      type: pinhole
      fov_deg: 36.87              # = throw ratio 1.5 across the width
      fov_type: horizontal
      distortion: {model: seed, k: [-0.015], p: [0.0, 0.0], q: [0.0002, 0.0]}
    brightness: {lumens: 6000}
  - name: right
    resolution: [1920, 1080]
    pose:
      position: [2.5, -3.0, 2.4]
      look_at: [2.5, 3.0, 1.25]
      up: [0.0, 0.0, 1.0]
    lens:
      type: pinhole
      throw_ratio: 1.5
      shift: [0.0, 0.0]
    brightness: {lumens: 6000}

viewer:
  position: [0.0, -2.0, 1.7]      # a standing visitor in front of the facade

content:
  scene: builtin:demo

effects: [inverse_square, incidence, blend, lens_distortion, vignetting]
blend: {gamma: 2.2, falloff: 0.15}
