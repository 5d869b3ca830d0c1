# Params for one `ptz_driver` process (one per camera):
#   ros2 run segame_ptz ptz_driver --ros-args --params-file config/ptz_driver.yaml
# The password lives in credentials_file (chmod 600), never here or on the command line.
ptz_driver:
  ros__parameters:
    camera_id: ptzcam01              # = sensor_id in the plan
    backend: reolink                 # reolink | onvif
    address: https://192.168.1.21    # Reolink serves HTTPS by default; HTTP must be enabled on the camera
    credentials_file: /etc/segame/ptzcam01.yaml
    tls_fingerprint: ""              # sha256 of the camera certificate: openssl s_client ... | openssl x509 -fingerprint -sha256
    insecure_tls: false
    calibration_file: /etc/segame/ptzcam01-calibration.json   # from ptz_calibrate
    home_heading: 0.0                # map heading of camera pan 0 [rad]
    pan_clockwise: true
    frame_id: map
    control_rate: 20.0               # [Hz]
    state_rate: 20.0                 # [Hz], >= 10
    request_timeout: 0.5             # [s]
    backoff_base: 0.5                # [s]
    backoff_max: 30.0                # [s]
    auth_retry: 60.0                 # [s]
    session_retry: 15.0              # [s]
    schedule_source: plan            # plan | parameters
