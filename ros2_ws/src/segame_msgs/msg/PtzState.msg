# State of one PTZ camera driver, published at >= 10 Hz, also while the link is down.

uint8 LINK_UP = 0
uint8 LINK_CONNECTING = 1
uint8 LINK_DOWN = 2
uint8 LINK_AUTH_FAILED = 3       # the camera refused the user name or password
uint8 LINK_CONFIG_ERROR = 4      # the driver's own configuration is unusable (backend, calibration, credentials file)
uint8 LINK_LOCKED_OUT = 5        # the camera refuses logins for a while (too many logins: Reolink -105)
uint8 LINK_SESSIONS_FULL = 6     # every session of the camera is taken (Reolink -5)

std_msgs/Header header          # stamp: time of the measurement (the pan's reading, while measured_valid; else
                                # the publication); frame_id: map frame
string camera_id
string plan_id                  # plan whose schedule is being tracked ("" = schedule from parameters)
float64 commanded_pan           # schedule psi(t) at header.stamp [rad], map frame, CCW positive
float64 measured_pan            # last pan read back from the camera [rad], map frame (NaN-free: valid only if measured_valid)
bool measured_valid             # false while no position has been read since (re)connect
float64 measured_pan_stddev     # 1-sigma of measured_pan [rad]: count quantisation, the calibration's scale
                                # error (large on nominal figures or a mismatch) and the motion over the reading's
                                # exchange (the camera read its position somewhere inside it)
float64 tracking_error          # measured - commanded, wrapped to [-pi, pi) [rad]
float64 commanded_rate          # pan rate the driver commands [rad/s], CCW positive
uint8 link_status
string link_detail              # e.g. "retrying in 4.0 s: connection refused"

# Is the driver's picture of the camera true? (segame_ptz/calibration_check.py)
uint8 CALIBRATION_UNCHECKED = 0  # calibrated, not enough steady motion seen yet
uint8 CALIBRATION_CONFIRMED = 1  # observed pan speeds agree with the calibration
uint8 CALIBRATION_NOMINAL = 2    # no calibration file: the camera model's nominal figures (angles may be off)
uint8 CALIBRATION_MISMATCH = 3   # observed pan speeds disagree with the calibration: measured_pan is wrong
uint8 calibration_status
float64 speed_ratio             # median observed / calibrated pan speed over recent steady moves (0 = none yet)
