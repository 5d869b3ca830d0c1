# Every live track of the tracker, predicted to one instant, and the tracks that ended since the last message.
std_msgs/Header header          # stamp: the instant every track is predicted to; frame_id: map frame
string plan_id                  # plan the tracks belong to ("" = no plan yet)
FusedTrack[] tracks
uint32[] ended                  # track_ids that ended (lost, or a new plan) since the previous message
