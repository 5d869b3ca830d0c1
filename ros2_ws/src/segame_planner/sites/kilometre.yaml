# 1 km x 1 km scale site, written by scripts/bench/make_kilometre_site.py --seed 7 (do not edit:
# rerun the script). Schema: docs/site-format.md. Units: metres, seconds, degrees where _deg.
name: kilometre
frame_id: map
map: {x_min: 0.0, x_max: 1000.0, y_min: 0.0, y_max: 1000.0}
attacker:
  start: [10.0, 10.0]
  goal: [990.0, 990.0]
  max_speed: 10.0
  horizon: 300.0
  steps: 300
  launch_offset: 0.0
  clearance: 2.0
model: {sigma: 0.01, decay_at_range: 0.1, peak_detection: 0.01, fov_sharpness: 4.0, boundary_epsilon: 0.5, occlusion: false}
sensor_types:
  directional: {range: 120.0, fov_deg: 40.0, half_sweep_deg: 45.0}
  omni: {range: 100.0}
buildings:
- id: b00
  vertices:
  - [218.37, 237.51]
  - [271.64, 237.51]
  - [271.64, 274.27]
  - [218.37, 274.27]
- id: b01
  vertices:
  - [696.93, 707.62]
  - [727.09, 707.62]
  - [727.09, 762.26]
  - [696.93, 762.26]
- id: b02
  vertices:
  - [72.34, 379.54]
  - [111.43, 379.54]
  - [111.43, 417.89]
  - [72.34, 417.89]
- id: b03
  vertices:
  - [367.63, 54.5]
  - [412.76, 54.5]
  - [412.76, 101.11]
  - [367.63, 101.11]
- id: b04
  vertices:
  - [555.49, 861.87]
  - [604.15, 861.87]
  - [604.15, 921.54]
  - [555.49, 921.54]
- id: b05
  vertices:
  - [844.42, 530.75]
  - [892.8, 530.75]
  - [892.8, 562.07]
  - [844.42, 562.07]
- id: b06
  vertices:
  - [199.43, 371.84]
  - [243.42, 371.84]
  - [243.42, 429.35]
  - [199.43, 429.35]
- id: b07
  vertices:
  - [382.72, 221.85]
  - [427.62, 221.85]
  - [427.62, 259.28]
  - [382.72, 259.28]
- id: b08
  vertices:
  - [515.09, 689.69]
  - [565.85, 689.69]
  - [565.85, 725.71]
  - [515.09, 725.71]
- id: b09
  vertices:
  - [687.33, 522.83]
  - [742.23, 522.83]
  - [742.23, 557.47]
  - [687.33, 557.47]
- id: b10
  vertices:
  - [48.06, 547.51]
  - [93.35, 547.51]
  - [93.35, 602.92]
  - [48.06, 602.92]
- id: b11
  vertices:
  - [389.22, 386.55]
  - [421.96, 386.55]
  - [421.96, 432.79]
  - [389.22, 432.79]
- id: b12
  vertices:
  - [539.89, 70.88]
  - [580.73, 70.88]
  - [580.73, 118.83]
  - [539.89, 118.83]
- id: b13
  vertices:
  - [202.52, 538.25]
  - [242.22, 538.25]
  - [242.22, 572.76]
  - [202.52, 572.76]
- id: b14
  vertices:
  - [542.97, 211.33]
  - [602.33, 211.33]
  - [602.33, 259.03]
  - [542.97, 259.03]
- id: b15
  vertices:
  - [379.06, 868.26]
  - [429.35, 868.26]
  - [429.35, 902.78]
  - [379.06, 902.78]
- id: b16
  vertices:
  - [856.58, 373.13]
  - [898.65, 373.13]
  - [898.65, 406.03]
  - [856.58, 406.03]
- id: b17
  vertices:
  - [553.64, 529.09]
  - [603.79, 529.09]
  - [603.79, 568.11]
  - [553.64, 568.11]
- id: b18
  vertices:
  - [397.99, 698.81]
  - [431.94, 698.81]
  - [431.94, 754.16]
  - [397.99, 754.16]
- id: b19
  vertices:
  - [714.25, 398.97]
  - [761.34, 398.97]
  - [761.34, 433.34]
  - [714.25, 433.34]
- id: b20
  vertices:
  - [364.41, 559.41]
  - [410.98, 559.41]
  - [410.98, 594.82]
  - [364.41, 594.82]
- id: b21
  vertices:
  - [551.82, 385.02]
  - [598.91, 385.02]
  - [598.91, 426.31]
  - [551.82, 426.31]
- id: b22
  vertices:
  - [60.87, 681.44]
  - [92.01, 681.44]
  - [92.01, 737.72]
  - [60.87, 737.72]
- id: b23
  vertices:
  - [698.88, 55.64]
  - [738.54, 55.64]
  - [738.54, 108.18]
  - [698.88, 108.18]
- id: b24
  vertices:
  - [205.55, 698.04]
  - [236.46, 698.04]
  - [236.46, 731.73]
  - [205.55, 731.73]
- id: b25
  vertices:
  - [717.26, 223.45]
  - [760.11, 223.45]
  - [760.11, 269.17]
  - [717.26, 269.17]
- id: b26
  vertices:
  - [231.06, 848.51]
  - [278.77, 848.51]
  - [278.77, 899.02]
  - [231.06, 899.02]
- id: b27
  vertices:
  - [847.74, 212.13]
  - [900.7, 212.13]
  - [900.7, 269.4]
  - [847.74, 269.4]
- id: b28
  vertices:
  - [50.96, 871.04]
  - [81.12, 871.04]
  - [81.12, 923.63]
  - [50.96, 923.63]
- id: b29
  vertices:
  - [871.14, 38.24]
  - [913.7, 38.24]
  - [913.7, 92.7]
  - [871.14, 92.7]
sensors:
- {id: d00, kind: directional, building: b16, psi0_deg: 267.4, pan_rate_deg_s: 7.59}
- {id: d01, kind: directional, building: b12, psi0_deg: 316.1, pan_rate_deg_s: 5.71}
- {id: d02, kind: directional, building: b04, psi0_deg: 332.2, pan_rate_deg_s: 5.65}
- {id: d03, kind: directional, building: b09, psi0_deg: 187.0, pan_rate_deg_s: -5.72}
- {id: d04, kind: directional, building: b00, psi0_deg: 90.4, pan_rate_deg_s: -7.8}
- {id: d05, kind: directional, building: b01, psi0_deg: 258.2, pan_rate_deg_s: 6.71}
- {id: d06, kind: directional, building: b23, psi0_deg: 349.8, pan_rate_deg_s: 6.52}
- {id: d07, kind: directional, building: b29, psi0_deg: 73.0, pan_rate_deg_s: -5.59}
- {id: d08, kind: directional, building: b27, psi0_deg: 76.6, pan_rate_deg_s: -4.2}
- {id: d09, kind: directional, building: b25, psi0_deg: 40.5, pan_rate_deg_s: -7.36}
- {id: d10, kind: directional, building: b17, psi0_deg: 172.5, pan_rate_deg_s: 6.42}
- {id: d11, kind: directional, building: b02, psi0_deg: 110.4, pan_rate_deg_s: -6.64}
- {id: d12, kind: directional, building: b21, psi0_deg: 167.7, pan_rate_deg_s: 7.85}
- {id: d13, kind: directional, building: b18, psi0_deg: 66.2, pan_rate_deg_s: -6.54}
- {id: d14, kind: directional, building: b19, psi0_deg: 148.1, pan_rate_deg_s: 4.25}
- {id: d15, kind: directional, building: b07, psi0_deg: 262.8, pan_rate_deg_s: -7.26}
- {id: d16, kind: directional, building: b08, psi0_deg: 328.8, pan_rate_deg_s: 4.45}
- {id: d17, kind: directional, building: b14, psi0_deg: 188.4, pan_rate_deg_s: 7.51}
- {id: d18, kind: directional, building: b15, psi0_deg: 16.8, pan_rate_deg_s: 7.66}
- {id: d19, kind: directional, building: b13, psi0_deg: 91.0, pan_rate_deg_s: -4.08}
- {id: o00, kind: omni, building: b11}
- {id: o01, kind: omni, building: b03}
- {id: o02, kind: omni, building: b05}
- {id: o03, kind: omni, building: b10}
- {id: o04, kind: omni, building: b06}
- {id: o05, kind: omni, building: b28}
- {id: o06, kind: omni, building: b26}
- {id: o07, kind: omni, building: b24}
- {id: o08, kind: omni, building: b20}
- {id: o09, kind: omni, building: b22}
- {id: o10, kind: omni, building: b16}
- {id: o11, kind: omni, building: b12}
- {id: o12, kind: omni, building: b04}
- {id: o13, kind: omni, building: b09}
- {id: o14, kind: omni, building: b00}
- {id: o15, kind: omni, building: b01}
- {id: o16, kind: omni, building: b23}
- {id: o17, kind: omni, building: b29}
- {id: o18, kind: omni, building: b27}
- {id: o19, kind: omni, building: b25}
