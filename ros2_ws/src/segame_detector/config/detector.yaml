# Params for `detector` processes, one per camera (docs/detector.md). Name each after its camera:
#   detector --ros-args -r __node:=det_ptzcam01 -p camera_id:=ptzcam01 --params-file config/detector.yaml
# `/**` holds what every camera shares; give each camera's video_url (and intrinsics_file where cameras
# differ) in a block of its own, keyed by the node name. Passwords live in credentials_file (chmod 600);
# {user} and {password} in video_url are filled from it and never logged.
/**:
  ros__parameters:
    credentials_file: camera.yaml
    intrinsics_file: ros2_ws/src/segame_detector/config/intrinsics_sim_640x360.yaml
    zoom_level: 0
    mount_source: plan               # plan (/segame/plan/mounts) | parameters (mount.x, mount.y, mount.z)
    frame_id: map
    frame_latency: 0.1               # [s] used only for a source without timestamps (the streams carry them)
    max_state_gap: 1.0               # [s] longest gap between PtzState readings a frame is placed in (a loaded driver reads every 0.2-0.6 s)
det_ptzcam01:
  ros__parameters:
    camera_id: ptzcam01
    # the sim's camera (address from the sim's cameras_file): HTTP-FLV, or RTSP rtsp://{user}:{password}@HOST:PORT/h264Preview_01_main
    video_url: "http://127.0.0.1:8080/flv?port=1935&app=bcs&stream=channel0_main.bcs&user={user}&password={password}"
