# The simulated facility, the whole chain: the planner solves the site; the sim flies the drone on the
# plan and serves one fake RLC-823A per directional camera; one ptz_driver and one detector per camera.
# Run from the repo root after `source scripts/env.sh` (docs/bringup.md):
#   segame_facility ros2_ws/src/segame_bringup/config/sim_facility.yaml --log-dir log/facility
# The sim writes each camera's addresses and home heading to <log-dir>/sim.cameras.yaml (the supervisor
# sets its cameras_file); each per_camera node below is made once per camera of that file, its params
# rendered from the template params file into <log-dir>/params/. Names with ${camera} are quoted: braces
# are YAML's flow syntax.
workdir: ../../../..          # the repo root, from ros2_ws/src/segame_bringup/config
stop: {sigint_s: 5.0, sigterm_s: 3.0, sigkill_s: 2.0}
nodes:
  - name: planner
    package: segame_planner
    executable: planner
    params_file: facility_planner.yaml
    ready: {after_s: 2.0}
  - name: sim
    package: segame_sim
    executable: sim
    params_file: facility_sim.yaml
    cameras_parameter: cameras_file   # ready once it has written its cameras (it needs the planner's plan)
    after: [planner]
    ready: {timeout_s: 300.0}
  - name: "ptz_${camera}"
    package: segame_ptz
    executable: ptz_driver
    per_camera: {of: sim}
    params_file: facility_ptz_driver.yaml
    ros_args: ["-r", "__node:=${node}"]
    after: [sim]
    ready: {after_s: 1.0}
    nice: 5                     # below the sim, which stands for the cameras' own hardware (docs/bringup.md)
  - name: "detector_${camera}"
    package: segame_detector
    executable: detector
    per_camera: {of: sim}
    params_file: facility_detector.yaml
    ros_args: ["-r", "__node:=${node}"]
    after: ["ptz_${camera}"]
    ready: {after_s: 1.0}
    nice: 5
