# Template of a real facility: copy, fill in, then
#   segame_facility my_facility.yaml --log-dir log/facility
# One ptz_driver and one detector per installed camera. Every params file names its camera's address and
# a credentials_file (YAML {username, password}, chmod 600); credentials never go in this file, in env or
# in ros_args. Paths are relative to this file's folder; workdir is where the nodes start.
workdir: .
stop:
  sigint_s: 5.0     # [s] a ptz_driver sends Stop to its camera on SIGINT: give it time
  sigterm_s: 3.0
  sigkill_s: 2.0
nodes:
  - name: planner
    package: segame_planner
    executable: planner
    params_file: planner.yaml          # site_file: your site
    ready: {after_s: 2.0}
  # - name: ptz_cam1
  #   package: segame_ptz
  #   executable: ptz_driver
  #   params_file: ptz_cam1.yaml       # address: http://192.0.2.10, credentials_file: cam1.credentials.yaml,
  #                                    # sensor_id, home heading (see segame_ptz/config/ptz_driver.yaml)
  #   ros_args: ["-r", "__node:=ptz_cam1"]
  #   after: [planner]
  #   ready: {after_s: 2.0}
  # - name: detector_cam1
  #   package: segame_detector
  #   executable: detector
  #   params_file: detector_cam1.yaml  # stream URL, intrinsics (see segame_detector/config/detector.yaml)
  #   ros_args: ["-r", "__node:=detector_cam1"]
  #   after: [ptz_cam1]
