# Ground truth of one simulated camera frame (segame_sim `sim`): where the drone is in it.

uint8 STATUS_IN_VIEW = 0        # in the frame and not hidden
uint8 STATUS_OCCLUDED = 1       # in the frame, behind a building
uint8 STATUS_OUT_OF_FRAME = 2   # outside the image (or behind the camera)
uint8 STATUS_NO_DRONE = 3       # nothing is flying

std_msgs/Header header          # stamp: the frame's mid-exposure time; frame_id: map frame
string camera_id
uint32 stream                   # which client's stream (1, 2, ...) the frame went to
uint32 frame                    # frame index within that stream
float64 pan                     # the camera's true pan at the frame [rad], map frame, CCW positive
uint8 status
float64 u                       # projection of the drone's centre: column [px] (NaN when behind the camera)
float64 v                       # row [px]
float64 size                    # the drone's rotor-to-rotor span in the image [px]
float64 range                   # camera to drone [m]
