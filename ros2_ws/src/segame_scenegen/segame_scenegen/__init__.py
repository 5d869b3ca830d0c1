"""segame_scenegen: a second scene generator for the detector, and the data splits (no ROS)."""
