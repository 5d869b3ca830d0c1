# The sim's camera at its default main stream (docs/detector.md, "Intrinsics file"): 640x360, 87 deg
# horizontal field of view, principal point at the pixel grid's middle, no distortion, level.
width: 640
height: 360
hfov_by_zoom: [1.5184364492350666]
