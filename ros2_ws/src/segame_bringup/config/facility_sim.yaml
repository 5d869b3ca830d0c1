# Params for the sim of sim_facility.yaml (paths relative to the facility's workdir, the repo root).
# credentials_file is the fake cameras' login, YAML {username, password}, chmod 600; write it before starting.
sim:
  ros__parameters:
    site_file: ros2_ws/src/segame_planner/sites/case_study.yaml   # the planner's site
    credentials_file: camera.yaml
    cameras_file: log/facility/cameras.yaml   # each camera's addresses and home heading (no credentials)
    path_source: plan
    seed: 0
