# Template of a real facility's cameras file (the schema the sim writes; docs/bringup.md): one entry per
# installed camera, keyed by the site's sensor_id. No credentials here.
cameras:
  ptzcam01:
    address: http://192.0.2.21                 # the camera's HTTP API (https: give tls_fingerprint in its params)
    onvif_address: http://192.0.2.21:8000      # optional
    rtsp_url: rtsp://{user}:{password}@192.0.2.21:554/h264Preview_01_main   # the login: placeholders only
    home_heading: 0.0                          # [rad] map heading of the camera's pan 0, CCW from +x (ptz_calibrate)
    mount: [47.5, 52.0, 4.0]                   # [m] map frame, as surveyed
    width: 3840                                # [px] main stream
    height: 2160
    hfov: 1.5184364492350666                   # [rad] RLC-823A at its wide end
  ptzcam02:
    address: http://192.0.2.22
    rtsp_url: rtsp://{user}:{password}@192.0.2.22:554/h264Preview_01_main
    home_heading: 1.5708
    mount: [30.0, 24.0, 5.0]
    width: 3840
    height: 2160
    hfov: 1.5184364492350666
