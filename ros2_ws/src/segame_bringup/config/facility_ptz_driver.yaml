# Template of each camera's ptz_driver params in sim_facility.yaml: ${field}s are filled from the sim's
# cameras file, one file per camera into <log-dir>/params/ (fields: docs/bringup.md); every parameter:
# ros2_ws/src/segame_ptz/config/ptz_driver.yaml. The password stays in credentials_file (chmod 600).
/**:
  ros__parameters:
    camera_id: ${camera}           # the plan's sensor_id
    backend: reolink
    address: ${address}            # the sim's fake RLC-823A HTTP API
    credentials_file: camera.yaml
    # the sim's fake RLC-823A axis, measured by ptz_calibrate (docs/tracker.md, "Calibration of the sim's
    # cameras"); without it the driver states the 25 % nominal counts-per-degree error in every pan sigma
    calibration_file: ros2_ws/src/segame_bringup/config/sim_camera_calibration.json
    home_heading: ${home_heading}  # [rad] map heading of the camera's pan 0, CCW from +x
    pan_clockwise: true
    schedule_source: plan          # phase psi(t) from the plan's epoch
    frame_id: map
