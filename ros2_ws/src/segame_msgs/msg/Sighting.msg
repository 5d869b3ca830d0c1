# One drone detection in one camera frame.

std_msgs/Header header          # stamp: frame capture time; frame_id: map frame
string camera_id
string plan_id
float64 pan_at_capture          # camera pan at capture [rad], map frame, CCW positive
uint32 box_x                    # pixel box: left column [px]
uint32 box_y                    # top row [px]
uint32 box_width                # [px]
uint32 box_height               # [px]
float64 score                   # detector confidence in [0, 1] [-]
geometry_msgs/Point ray_origin  # camera position [m], map frame
float64 bearing                 # bearing of the ray to the detection [rad], map frame, CCW positive
float64 bearing_stddev          # 1-sigma uncertainty of the bearing [rad]
uint32 track_id                 # id of the track this sighting belongs to (0 = untracked)
