"""The layer every segame node stands on: rclpy and messages only, never the solver or OpenCV."""
