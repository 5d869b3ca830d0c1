# tracker node (segame_tracker): `tracker --ros-args --params-file config/tracker.yaml`. docs/tracker.md.
/**:
  ros__parameters:
    frame_id: map
    publish_rate: 10.0          # [Hz] /segame/tracks
    sightings_topic: /segame/sightings
    tracks_topic: /segame/tracks
    mounts_topic: /segame/plan/mounts
    process_noise: 0.02         # [m^2/s^3] quiet mode's white acceleration, each axis: IMM, fitted on FIT seeds (docs)
    manoeuvre_noise: 1.0         # [m^2/s^3] the manoeuvring mode's (IMM); equal to process_noise: one CV filter
    quiet_time: 10.0            # [s] mean time before a manoeuvre (IMM switching rate)
    manoeuvre_time: 1.0         # [s] mean duration of a manoeuvre
    initial_speed_sigma: 2.0    # [m/s] velocity 1-sigma of a new 3-D track
    max_speed: 5.0              # [m/s] motion allowed between two cameras' rays when pairing them
    gate_probability: 0.999     # chi-square gates on angle residuals
    pair_window: 0.3            # [s] two cameras' rays this close in time may be triangulated together
    max_range: 100.0            # [m]
    max_initial_sigma: 5.0      # [m] loosest triangulation that starts a 3-D track
    max_position_sigma: 25.0    # [m] a 3-D track looser than this ends
    lost_timeout: 2.0           # [s] a track no sighting updates for this long ends
    single_camera_hold: 2.0     # [s] a 3-D track one camera alone has held this long is a ray again
    confirm_updates: 10         # sightings, from >= 2 cameras, before a 3-D track is confirmed
    max_misses: 5               # consecutive gate misses before a detector track is unlinked
    max_tracks: 32
    reorder_delay: 0.2          # [s] sightings are filtered in capture order once this old, and once no camera
    max_reorder_delay: 1.5      # [s]   can still send an earlier one (its latency), waiting this at most
    retrodiction_window: 5.0    # [s] a later sighting is filtered at its capture time, back this far
    max_pending: 5000
    max_future: 1.0             # [s]
    coast_frames: 6             # a cued track outlives lost_timeout by up to this many of its camera's frames
    cue_cameras: 1              # cameras of the plan cueing at once (docs/tracker.md)
