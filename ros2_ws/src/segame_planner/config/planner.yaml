# Params for `planner` on the bundled case study:
#   ros2 run segame_planner planner --ros-args --params-file config/planner.yaml
# site_file "" means the bundled case_study site (installed in share/segame_planner/sites).
planner:
  ros__parameters:
    site_file: ""
    frame_id: map
    schedule_epoch: 0.0          # 0 = phase the schedules from the moment the plan is published
    publish_markers: true
    publish_placement: lne       # lne | robust (double-oracle placement; set solver.robust_rounds > 0)
    diagnostics_period: 1.0      # [s]
    solver:
      initializer: grid          # grid | stp_rrt | straight
      tolerance: 2.0e-4          # both residuals / J [1/m]
      max_rounds: 40
      max_reinitializations: 8
      descent_rounds: 60         # last-resort descent start after every start failed (0 = off)
      occlusion: false
      seed: 0
      exploitability: true
      robust_rounds: 0             # e.g. 6: placement robust to the global attacker
      unconverged_robust_rounds: 6 # no stationary pair: the robust placement, published when more secure
      deadline: 0.0                # [s] for one solve, 0 = none: then the pair found so far is published
