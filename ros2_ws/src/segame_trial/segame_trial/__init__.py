"""Trial scoring and detection-model calibration; no module here imports ROS."""
