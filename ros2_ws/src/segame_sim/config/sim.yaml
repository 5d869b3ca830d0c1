# Params for the `sim` node (docs/sim.md): the simulated facility of one site.
#   sim --ros-args --params-file config/sim.yaml
# Paths are relative to where the node starts; the credentials file (username, password; chmod 600) is the
# fake cameras' login, the one every driver and detector of this facility is given.
sim:
  ros__parameters:
    site_file: ros2_ws/src/segame_planner/sites/airfield.yaml   # the planner's site (its hash must match the plan's)
    credentials_file: camera.yaml    # YAML {username, password} of every fake camera
    cameras: [""]                    # sensor ids to simulate; [""] = every directional mount of the plan
    cameras_file: ""                 # YAML the sim writes each camera's addresses and home heading to
    base_port: 0                     # first camera's HTTP port (then +1 each); 0 = any free
    rtsp_base_port: 0                # first camera's RTSP port; 0 = any free
    onvif_base_port: 0               # first camera's ONVIF port; 0 = any free
    video_width: 640                 # [px] main stream (the sub stream is half)
    video_height: 360                # [px]
    video_fps: 15.0                  # [1/s] one render per tick, shared by every client
    video_hfov: 1.5184364492350666   # [rad] 87 deg, the RLC-823A's wide end
    counts_per_degree: 20.0          # fake cameras' pan counts per degree
    publish_images: false            # also /segame/sim/<camera>/image (sensor_msgs/Image, bgr8)
    image_frame_id: "{camera}_optical_frame"
    seed: 0                          # clutter, noise and gust seed
    path_source: plan                # plan | straight | csv | pose | none
    path_csv: ""                     # path_source csv: t_s, x_m, y_m[, z_m] after launch
    pose_topic: /segame/redteam/pose # path_source pose: geometry_msgs/PoseStamped setpoints
    launch_delay: 5.0                # [s] straight/csv: launch after start
    altitude: 3.0                    # [m] where the path gives none
    max_speed: 0.0                   # [m/s] 0 = the site's attacker.max_speed (a plan needing more is refused)
    max_accel: 2.0                   # [m/s^2]
    wind_x: 0.0                      # [m/s] mean wind east
    wind_y: 0.0                      # [m/s] mean wind north
    gust: 0.0                        # [m/s] gust amplitude
    truth_rate: 50.0                 # [Hz] Odometry on /segame/sim/truth (its own thread)
    truth_log_dir: ""                # one truth CSV per camera here; "" = none
    frame_id: map
    child_frame_id: drone
