# The sightings of one camera frame (empty frames are not published).
std_msgs/Header header          # stamp: the frame's capture time; frame_id: map frame
Sighting[] sightings
