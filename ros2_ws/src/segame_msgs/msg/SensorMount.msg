# Where one sensor of the plan is mounted and how it pans.

string sensor_id             # unique id within the site (e.g. "ptzcam01")
string building_id           # id of the building whose boundary carries the sensor
geometry_msgs/Point position # mount position in the plan's frame [m]; z = the sensor's mount_height above ground
SensorSpec spec
PanSchedule schedule         # for omni sensors: psi0 = 0, half_sweep = 0, period = 1
