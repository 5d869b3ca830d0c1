# Airfield like the paper's demonstration (Sec. IV-D): a runway strip with hangars and a terminal,
# three PTZ cameras (RLC-823A-like: 30 deg FOV at zoom 0, pan within +-8 deg/s) and two omni radars.
# The attacker crosses from the south-west field corner to the apron in the north-east.
name: airfield
frame_id: map
map: {x_min: 0.0, x_max: 120.0, y_min: 0.0, y_max: 80.0}
attacker:
  start: [4.0, 4.0]
  goal: [112.0, 72.0]
  max_speed: 2.5
  horizon: 80.0
  steps: 80
  launch_offset: 0.0
  clearance: 1.0
model:
  sigma: 0.01
  decay_at_range: 0.1
  peak_detection: 0.01
  fov_sharpness: 4.0
  boundary_epsilon: 0.5
  occlusion: false
sensor_types:
  directional: {range: 35.0, fov_deg: 30.0, half_sweep_deg: 50.0}
  omni: {range: 25.0}
buildings:
  - {id: runway_tower, vertices: [[55, 36], [62, 36], [62, 44], [55, 44]]}
  - {id: hangar_west, vertices: [[15, 50], [35, 50], [35, 65], [15, 65]]}
  - {id: hangar_east, vertices: [[40, 52], [55, 52], [55, 66], [40, 66]]}
  - {id: terminal, vertices: [[75, 55], [100, 52], [104, 64], [78, 68]]}
  - {id: fuel_depot, vertices: [[85, 15], [97, 15], [97, 27], [85, 27]]}
  - {id: maintenance, vertices: [[25, 10], [40, 10], [42, 22], [27, 24]]}
sensors:
  - {id: ptzcam01, kind: directional, building: hangar_east, psi0_deg: 270, pan_rate_deg_s: 6}
  - {id: ptzcam02, kind: directional, building: terminal, psi0_deg: 225, pan_rate_deg_s: -7}
  - {id: ptzcam03, kind: directional, building: runway_tower, psi0_deg: 0, pan_rate_deg_s: 8}
  - {id: radar01, kind: omni, building: maintenance}
  - {id: radar02, kind: omni, building: fuel_depot}
