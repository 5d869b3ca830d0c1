# Params for `ptz_driver` processes, one per camera. Name each process after its camera (the plan's
# sensor_id) and one file holds them all:
#   ros2 run segame_ptz ptz_driver --ros-args -r __node:=ptzcam01 --params-file config/ptz_driver.yaml
#   ros2 run segame_ptz ptz_driver --ros-args -r __node:=ptzcam02 --params-file config/ptz_driver.yaml
# `/**` holds what every camera shares; each camera's block what is its own (camera_id defaults to the
# node's name). Passwords live in each credentials_file (chmod 600), never here or on the command line.
/**:
  ros__parameters:
    backend: reolink                 # reolink | onvif
    frame_id: map
    control_rate: 20.0               # [Hz]
    state_rate: 20.0                 # [Hz], >= 10
    request_timeout: 0.5             # [s] total deadline of every camera exchange
    backoff_base: 0.5                # [s]
    backoff_max: 30.0                # [s]
    auth_retry: 60.0                 # [s]
    session_retry: 15.0              # [s]
    login_budget: 4                  # login attempts per minute across reconnects (one kept for a Stop)
    schedule_source: plan            # plan | parameters
    cue_mode: "off"                  # off | on_confirm: hold a confirmed track the tracker names this camera for
    cue_max_time: 15.0               # [s] longest cue (docs/tracker.md)
    insecure_tls: false
ptzcam01:
  ros__parameters:
    # HTTP must be enabled on the camera; for HTTPS give address https://... and tls_fingerprint (sha256
    # of its certificate: openssl s_client -connect IP:443 </dev/null | openssl x509 -fingerprint -sha256)
    address: http://192.168.1.21
    tls_fingerprint: ""
    credentials_file: /etc/segame/ptzcam01.yaml
    calibration_file: /etc/segame/ptzcam01-calibration.json   # from ptz_calibrate
    home_heading: 0.0                # map heading of camera pan 0 [rad], CCW from +x
    pan_clockwise: true
ptzcam02:
  ros__parameters:
    address: http://192.168.1.22
    tls_fingerprint: ""
    credentials_file: /etc/segame/ptzcam02.yaml
    calibration_file: /etc/segame/ptzcam02-calibration.json
    home_heading: 1.5708
    pan_clockwise: true
