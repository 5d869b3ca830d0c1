# viewer node (segame_viewer): `viewer --ros-args --params-file config/viewer.yaml`. docs/viewer.md.
/**:
  ros__parameters:
    host: 127.0.0.1             # this machine only; 0.0.0.0 serves every interface (no authentication)
    port: 8765                  # Foxglove app: Open connection -> ws://127.0.0.1:8765
    site_file: ""               # site YAML whose buildings are drawn, e.g. ros2_ws/src/segame_planner/sites/case_study.yaml
    frame_id: map
    wedge_rate: 10.0            # [Hz] per camera
    image_rate: 5.0             # [Hz] per camera, JPEG
    jpeg_quality: 70
    ray_length: 60.0            # [m]
    sighting_lifetime: 0.5      # [s]
    truth_topic: /segame/sim/truth
