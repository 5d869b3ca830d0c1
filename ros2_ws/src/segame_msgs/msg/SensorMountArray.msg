# The defender's placement: every sensor mount of one plan.

std_msgs/Header header       # frame_id: the site's map frame; stamp: when the plan was published
string plan_id               # unique id of the plan every downstream message refers to
string site_hash             # sha256 of the site file the plan was solved for
SensorMount[] mounts
