# One drone detection in one camera frame (segame_ptz detector; docs/detector.md).

std_msgs/Header header          # stamp: the frame's capture time; frame_id: map frame
string camera_id                # the plan's sensor_id of the camera
string plan_id                  # plan whose mount the ray starts from ("" = mount from parameters)
float64 pan_at_capture          # camera pan at capture [rad], map frame, CCW positive
uint32 box_x                    # pixel box: left column [px]
uint32 box_y                    # top row [px]
uint32 box_width                # [px]
uint32 box_height               # [px]
float64 u                       # silhouette centroid (each pixel by the share the target covers): column [px] (pixel centres at integers)
float64 v                       # row [px]
float64 score                   # track confidence in [0, 1] [-]
geometry_msgs/Point ray_origin  # camera position [m], map frame
float64 bearing                 # bearing of the ray to the detection [rad], map frame, CCW from +x
float64 bearing_stddev          # 1-sigma uncertainty of the bearing (centroid and pan) [rad]
float64 elevation               # elevation of the ray above the horizontal [rad]
float64 elevation_stddev        # 1-sigma uncertainty of the elevation [rad]
uint32 track_id                 # id of the track this sighting belongs to, unique per detector run (0 = untracked)
