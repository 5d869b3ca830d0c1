# Template of each real camera's detector params (${field}s from the cameras file, docs/bringup.md); every
# parameter: ros2_ws/src/segame_detector/config/detector.yaml and docs/detector.md.
/**:
  ros__parameters:
    camera_id: ${camera}
    video_url: ${rtsp_url}           # {user} and {password} in it are filled from credentials_file, never logged
    credentials_file: /etc/segame/${camera}.yaml
    intrinsics_file: /etc/segame/${camera}-intrinsics.yaml          # docs/detector.md, "Intrinsics file"
    mount_source: plan
    frame_id: map
