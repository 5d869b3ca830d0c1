# The simulated facility: the planner solves the site, the sim flies the drone on the plan and serves one
# fake Reolink per directional camera. Run from the repo root after `source scripts/env.sh`:
#   segame_facility ros2_ws/src/segame_bringup/config/sim_facility.yaml --log-dir log/facility
# Not yet here: a ptz_driver and a detector per camera. Their addresses are known only once the sim has
# started its cameras (any free port; it writes them to cameras_file), so their params cannot be written
# statically; see docs/bringup.md.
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
    after: [planner]
    ready: {file: log/facility/cameras.yaml, timeout_s: 300.0}   # written once the plan's cameras serve
