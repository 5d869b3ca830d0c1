# The paper's case study (Sec. IV-B, Table I) with the intruder entering anywhere on the map's west or south edge and
# ending anywhere in the north-east corner's 15 m square (docs/model.md, "Entry segments and goal regions"); map,
# buildings and sensors are case_study.yaml's.
# Schema: docs/site-format.md. Units: metres, seconds; angles in degrees where the key says _deg.
name: case_study_edges
frame_id: map
map: {x_min: 0.0, x_max: 100.0, y_min: 0.0, y_max: 100.0}
attacker:
  missions:
    - {entry: [[0.0, 0.0], [0.0, 100.0]], goal_region: [[85.0, 85.0], [100.0, 85.0], [100.0, 100.0], [85.0, 100.0]]}
    - {entry: [[0.0, 0.0], [100.0, 0.0]], goal_region: [[85.0, 85.0], [100.0, 85.0], [100.0, 100.0], [85.0, 100.0]]}
  max_speed: 2.0        # [m/s]
  horizon: 100.0        # T_f [s]
  steps: 100            # N, so dt = 1 s
  launch_offset: 0.0    # time of z_0 after the schedule epoch [s]
  clearance: 1.0        # from building walls [m]
model:
  sigma: 0.01
  decay_at_range: 0.1
  peak_detection: 0.01
  fov_sharpness: 4.0
  boundary_epsilon: 0.5
  occlusion: false
sensor_types:
  directional: {range: 30.0, fov_deg: 30.0, half_sweep_deg: 60.0}
  omni: {range: 30.0}
buildings:
  - {id: b1, vertices: [[20, 15], [35, 15], [35, 30], [20, 30]]}
  - {id: b2, vertices: [[55, 10], [75, 12], [72, 28], [58, 25]]}
  - {id: b3, vertices: [[15, 50], [30, 45], [35, 60], [22, 68]]}
  - {id: b4, vertices: [[45, 42], [60, 40], [62, 55], [48, 58]]}
  - {id: b5, vertices: [[75, 45], [88, 45], [88, 62], [75, 62]]}
  - {id: b6, vertices: [[40, 75], [58, 72], [60, 88], [42, 90]]}
sensors:
  - {id: d1, kind: directional, building: b1, psi0_deg: 45, pan_rate_deg_s: 8}
  - {id: d2, kind: directional, building: b2, psi0_deg: 120, pan_rate_deg_s: -6}
  - {id: d3, kind: directional, building: b4, psi0_deg: 200, pan_rate_deg_s: 10}
  - {id: d4, kind: directional, building: b5, psi0_deg: 270, pan_rate_deg_s: -9}
  - {id: d5, kind: directional, building: b6, psi0_deg: 0, pan_rate_deg_s: 5}
  - {id: o1, kind: omni, building: b1}
  - {id: o2, kind: omni, building: b3}
  - {id: o3, kind: omni, building: b4}
  - {id: o4, kind: omni, building: b5}
  - {id: o5, kind: omni, building: b6}
