# Template of each camera's detector params in sim_facility.yaml: ${field}s are filled from the sim's
# cameras file (docs/bringup.md); every parameter: ros2_ws/src/segame_detector/config/detector.yaml and
# docs/detector.md. {user} and {password} in the stream URL are the detector's to fill from credentials_file.
/**:
  ros__parameters:
    camera_id: ${camera}
    video_url: ${flv_url}          # the camera's HTTP-FLV main stream (its timestamps are the capture times)
    credentials_file: camera.yaml
    intrinsics_file: ros2_ws/src/segame_detector/config/intrinsics_sim_640x360_30deg.yaml   # the sim's camera at video_hfov 30 deg
    mount_source: plan             # the camera's position from /segame/plan/mounts
    frame_id: map
