# State of one PTZ camera driver, published at >= 10 Hz, also while the link is down.

uint8 LINK_UP = 0
uint8 LINK_CONNECTING = 1
uint8 LINK_DOWN = 2
uint8 LINK_AUTH_FAILED = 3       # the camera refused the user name or password
uint8 LINK_CONFIG_ERROR = 4      # the driver's own configuration is unusable (backend, calibration, credentials file)
uint8 LINK_LOCKED_OUT = 5        # the camera refuses logins for a while (too many logins: Reolink -105)
uint8 LINK_SESSIONS_FULL = 6     # every session of the camera is taken (Reolink -5)

std_msgs/Header header          # stamp: time of the measurement; frame_id: map frame
string camera_id
string plan_id                  # plan whose schedule is being tracked ("" = schedule from parameters)
float64 commanded_pan           # schedule psi(t) at header.stamp [rad], map frame, CCW positive
float64 measured_pan            # last pan read back from the camera [rad], map frame (NaN-free: valid only if measured_valid)
bool measured_valid             # false while no position has been read since (re)connect
float64 tracking_error          # measured - commanded, wrapped to [-pi, pi) [rad]
float64 commanded_rate          # pan rate the driver commands [rad/s], CCW positive
uint8 link_status
string link_detail              # e.g. "retrying in 4.0 s: connection refused"
