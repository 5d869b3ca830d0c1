"""The simulated world without ROS or pixels: buildings, drone and clutter as pure functions of time."""
