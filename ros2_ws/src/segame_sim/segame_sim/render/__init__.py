"""Pixels of the simulated world, without ROS: the pinhole camera, one frame and its truth, clips."""
