# Params for the planner of sim_facility.yaml (paths relative to the facility's workdir, the repo root).
planner:
  ros__parameters:
    site_file: ros2_ws/src/segame_planner/sites/case_study.yaml
    frame_id: map
