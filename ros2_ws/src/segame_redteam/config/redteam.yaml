# redteam --ros-args --params-file redteam.yaml   (docs/redteam.md)
redteam:
  ros__parameters:
    site_file: ros2_ws/src/segame_planner/sites/airfield.yaml
    vehicle: mavlink                 # mavlink | crazyflie
    url: udpout:127.0.0.1:14540      # pymavlink connection string; crazyflie: udp://127.0.0.1:19850
    flavour: px4                     # px4 | ardupilot
    gcs_system_id: 255               # MAVLink system id of this ground station (QGC also uses 255: give one apart)
    gcs_component_id: 190            # MAV_COMP_ID_MISSIONPLANNER
    path_source: plan                # plan | straight | csv
    path_csv: ""
    launch_delay: 20.0               # straight/csv: launch this long after the node starts [s]
    altitude: 3.0                    # [m] where the path has no height
    vehicle_origin: [4.0, 4.0, 0.0]  # map position of the vehicle's local NED origin (where it arms) [m]
    allow_arm: false                 # the range officer's switch
    geofence_margin: 5.0             # [m] around the site's map box
    ceiling: 30.0                    # [m]
    link_timeout: 1.5                # [s] vehicle silent: hold
    link_land_after: 5.0             # [s] after the link went silent: land
    low_battery_pct: 25.0
    end_action: land                 # hold | land
    sweep_period: 0.0                # 0: the plan's common sweep period
    launch_lead: 1.0
    setpoint_rate: 20.0
    upload_mission: true
    truth_log: ""
