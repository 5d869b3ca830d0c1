# The sim's camera as the bundled sites' directional sensors see (fov_deg: 30, what the planner plans its
# wedges with; the sim facility's video_hfov): 640x360, 30 deg horizontal field of view, principal point at
# the pixel grid's middle, no distortion, level (docs/detector.md, "Intrinsics file").
width: 640
height: 360
hfov_by_zoom: [0.5235987755982988]
