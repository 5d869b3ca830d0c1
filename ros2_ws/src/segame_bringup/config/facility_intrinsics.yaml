# The sim facility's cameras as facility_sim.yaml serves them (docs/detector.md, "Intrinsics file"): 640x360,
# zoomed to the plan's 30 deg horizontal field of view (the site's sensor_types.directional.fov_deg, the view
# the planner's P_d counts), principal point at the pixel grid's middle, no distortion, level. The detector
# scales it to the stream's size (same 16:9, same hfov).
width: 640
height: 360
hfov_by_zoom: [0.5235987755982988]
