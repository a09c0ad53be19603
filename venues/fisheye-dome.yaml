# A 6 m dome tilted 30 deg towards the audience (-Y), filled by one projector with a 180 deg
# fisheye lens at the dome's centre, aimed at the tilted zenith (a "domemaster" setup).
version: 1
name: fisheye-dome
description: "6 m dome tilted 30 deg, one 4096x2160 projector with a 180 deg equidistant fisheye"

surfaces:
  - type: dome
    name: dome
    center: [0.0, 0.0, 1.0]       # spring-line centre 1 m above the floor
    radius_m: 3.0
    tilt_deg: 30.0                # zenith leans towards -Y: axis = [0, -0.5, 0.866]
    elevation_deg: [0.0, 90.0]
    segments: 128

projectors:
  - name: fisheye
    resolution: [4096, 2160]
    pose:
      position: [0.0, 0.0, 1.0]   # the lens at the dome centre
      look_at: [0.0, -0.5, 1.8660254]   # centre + tilted axis
      up: [0.0, -1.0, 0.0]        # picture-up towards the front of the dome (the audience's view)
    lens:
      type: fisheye
      model: "universal:fov=180,k=0,fov_type=vertical"   # equidistant; the image circle fills the height
    brightness: {lumens: 8000, gamma: 2.2, vignetting: 0.2}

viewer:
  position: [0.0, 1.0, 1.2]       # seated behind the centre, looking at the tilted front
  orientation: {yaw_deg: 0.0, pitch_deg: 30.0, roll_deg: 0.0}

content:
  scene: builtin:demo

effects: [inverse_square, incidence, lens_distortion, vignetting]
