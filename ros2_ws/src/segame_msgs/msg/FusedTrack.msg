# One drone track fused from every camera's sightings (segame_tracker; docs/tracker.md).

uint8 KIND_RAY = 0              # seen by one camera only: a ray, range unknown (position, velocity, covariance unset)
uint8 KIND_FUSED = 1            # triangulated from two or more cameras: a 3-D constant-velocity state

std_msgs/Header header          # stamp: the instant the state is predicted to; frame_id: map frame
uint32 track_id                 # unique per tracker run; kept when a ray track is promoted to 3-D or demoted back
string plan_id                  # plan whose mounts the rays start from
uint8 kind
bool confirmed                  # KIND_FUSED with confirm_updates sightings from at least two cameras
geometry_msgs/Point position    # [m] map frame (KIND_FUSED)
geometry_msgs/Vector3 velocity  # [m/s] map frame (KIND_FUSED)
float64[36] covariance          # row-major 6x6 of (x, y, z, vx, vy, vz) [m, m/s] (KIND_FUSED)
geometry_msgs/Point ray_origin  # KIND_RAY: the camera's mount [m], map frame
float64 bearing                 # KIND_RAY: the last ray's bearing [rad], map frame, CCW from +x
float64 bearing_stddev          # [rad] 1-sigma
float64 elevation               # KIND_RAY: the last ray's elevation above the horizontal [rad]
float64 elevation_stddev        # [rad] 1-sigma
string[] cameras                # camera_ids whose sightings updated the track within lost_timeout
string cue_camera               # the camera the cue policy gives this track ("" = none)
builtin_interfaces/Time first_seen
builtin_interfaces/Time last_update  # capture time of the newest sighting filtered into it
uint32 updates                  # sightings filtered into it
