# The predicted (best-response) attacker path with timing. Also published as nav_msgs/Path for RViz.

std_msgs/Header header       # frame_id: the site's map frame
string plan_id
string site_hash
builtin_interfaces/Time launch_time  # absolute time of waypoint 0 (= schedule epoch + launch offset)
geometry_msgs/Point[] waypoints      # z_0 .. z_N [m]; z_0 = start, z_N = goal
float64[] times                      # time of each waypoint after launch_time [s], same length as waypoints
float64 max_speed                    # speed limit the path respects [m/s]
float64 detection_probability        # predicted P_d of this path against the plan's mounts [-]
float64 cumulative_hazard            # predicted J = -sum ln(1 - K) [-]
