# Template of each real camera's ptz_driver params (${field}s from the cameras file, docs/bringup.md); every
# parameter: ros2_ws/src/segame_ptz/config/ptz_driver.yaml.
/**:
  ros__parameters:
    camera_id: ${camera}
    backend: reolink                 # reolink | onvif
    address: ${address}
    tls_fingerprint: ""              # https only: sha256 of the camera's certificate
    credentials_file: /etc/segame/${camera}.yaml                     # chmod 600
    calibration_file: /etc/segame/${camera}-calibration.json         # from ptz_calibrate
    home_heading: ${home_heading}
    pan_clockwise: true
    schedule_source: plan
    frame_id: map
