# Template of a real facility: copy this file and the three it names (real_cameras, real_ptz_driver,
# real_detector .template.yaml) beside each other, fill them in, then
#   segame_facility my_facility.yaml --log-dir log/facility
# One ptz_driver and one detector per camera of the cameras file (docs/bringup.md, "One node per camera").
# Credentials never go in these files, in env or in ros_args: each params file names a credentials_file
# (YAML {username, password}, chmod 600). Paths are relative to this file's folder; workdir is where the
# nodes start (relative paths inside params files are relative to it).
workdir: .
stop:
  sigint_s: 5.0     # [s] a ptz_driver sends Stop to its camera on SIGINT: give it time
  sigterm_s: 3.0
  sigkill_s: 2.0
nodes:
  - name: planner
    package: segame_planner
    executable: planner
    params_file: planner.yaml          # your site_file (segame_planner/config/planner.yaml lists the rest)
    ready: {after_s: 2.0}
  - name: "ptz_${camera}"
    package: segame_ptz
    executable: ptz_driver
    per_camera: {file: real_cameras.template.yaml}   # your cameras file
    params_file: real_ptz_driver.template.yaml
    ros_args: ["-r", "__node:=${node}"]
    after: [planner]
    ready: {after_s: 2.0}
  - name: "detector_${camera}"
    package: segame_detector
    executable: detector
    per_camera: {file: real_cameras.template.yaml}
    params_file: real_detector.template.yaml
    ros_args: ["-r", "__node:=${node}"]
    after: ["ptz_${camera}"]
