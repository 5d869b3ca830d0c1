# Params for the sim of sim_facility.yaml (paths relative to the facility's workdir, the repo root); every
# parameter: ros2_ws/src/segame_sim/config/sim.yaml and docs/sim.md. cameras_file is set by the supervisor.
# credentials_file is the fake cameras' login, YAML {username, password}, chmod 600; write it before starting.
sim:
  ros__parameters:
    site_file: ros2_ws/src/segame_planner/sites/airfield.yaml   # the planner's site
    credentials_file: camera.yaml
    path_source: plan              # fly the planner's attacker path
    max_speed: 0.0                 # [m/s] 0 = the site's attacker.max_speed, as the planner plans with
    video_width: 640               # [px] the detector's intrinsics scale with the width (same 16:9, same hfov)
    video_height: 360
    video_hfov: 0.5235987755982988   # [rad] 30 deg, the site's directional fov_deg: the wedge the plan sweeps
    video_fps: 15.0
    seed: 0
