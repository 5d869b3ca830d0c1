# Params for the planner of sim_facility.yaml (paths relative to the facility's workdir, the repo root);
# every parameter: ros2_ws/src/segame_planner/config/planner.yaml. The sim and the planner must read the
# same site file (the plan carries its hash).
planner:
  ros__parameters:
    site_file: ros2_ws/src/segame_planner/sites/airfield.yaml
    frame_id: map
