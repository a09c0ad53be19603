# A 3 m CAVE: front, left and right walls and the floor, each lit by its own short-throw
# projector (front projection from above and behind the user), and a head-tracked viewer.
version: 1
name: cave
description: "3 m CAVE (front, left, right, floor) with four projectors and a head-tracked viewer"

surfaces:
  - {type: plane, name: front, center: [0.0, 1.5, 1.5], normal: [0.0, -1.0, 0.0], up: [0.0, 0.0, 1.0], size_m: [3.0, 3.0]}
  - {type: plane, name: left, center: [-1.5, 0.0, 1.5], normal: [1.0, 0.0, 0.0], up: [0.0, 0.0, 1.0], size_m: [3.0, 3.0]}
  - {type: plane, name: right, center: [1.5, 0.0, 1.5], normal: [-1.0, 0.0, 0.0], up: [0.0, 0.0, 1.0], size_m: [3.0, 3.0]}
  - {type: plane, name: floor, center: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], up: [0.0, 1.0, 0.0], size_m: [3.0, 3.0]}

projectors:
  - name: front
    resolution: [1400, 1050]
    pose: {position: [0.0, -1.45, 2.9], look_at: [0.0, 1.5, 1.5], up: [0.0, 0.0, 1.0]}
    lens: {type: pinhole, throw_ratio: 0.8}
  - name: left
    resolution: [1400, 1050]
    pose: {position: [1.45, 0.0, 2.9], look_at: [-1.5, 0.0, 1.5], up: [0.0, 0.0, 1.0]}
    lens: {type: pinhole, throw_ratio: 0.8}
  - name: right
    resolution: [1400, 1050]
    pose: {position: [-1.45, 0.0, 2.9], look_at: [1.5, 0.0, 1.5], up: [0.0, 0.0, 1.0]}
    lens: {type: pinhole, throw_ratio: 0.8}
  - name: floor
    resolution: [1400, 1050]
    pose:
      # straight down from 3.4 m, picture-up towards the front wall (+Y): OpenCV columns
      # x = +X (right), y = -Y (picture-down), z = -Z (optical axis)
      world_from_projector:
        - [1.0,  0.0,  0.0, 0.0]
        - [0.0, -1.0,  0.0, 0.0]
        - [0.0,  0.0, -1.0, 3.4]
        - [0.0,  0.0,  0.0, 1.0]
    lens: {type: pinhole, throw_ratio: 0.85}

viewer:
  position: [0.0, 0.0, 1.7]
  orientation: {yaw_deg: 0.0, pitch_deg: 0.0, roll_deg: 0.0}
  tracking:
    port: "socket://127.0.0.1:7000"
    baud: 115200
    parity: N
    protocol: vstk-ascii
    # the tracker reports millimetres with its x axis along the venue's +Y, origin on the floor centre
    venue_from_tracker:
      - [0.0,   -0.001, 0.0,   0.0]
      - [0.001,  0.0,   0.0,   0.0]
      - [0.0,    0.0,   0.001, 0.0]
      - [0.0,    0.0,   0.0,   1.0]

content:
  scene: builtin:demo

effects: [inverse_square, incidence, blend, vignetting]
blend: {gamma: 2.2, falloff: 0.05}
