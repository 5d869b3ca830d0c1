# Triangular pan schedule of a directional sensor, phased from a shared epoch:
#   psi(t) = psi0 + (2 half_sweep / pi) asin(sin(2 pi (t - epoch) / period))
# Angles in the map frame, counter-clockwise positive from +x (REP 103).

float64 psi0                 # centre heading of the sweep [rad]
float64 half_sweep           # half-sweep amplitude [rad]; its sign is the initial pan direction (+ = CCW)
float64 period               # sweep period T [s] (> 0); mean pan speed = 4 |half_sweep| / period [rad/s]
builtin_interfaces/Time epoch  # time t at which psi = psi0 and the pan starts (ROS time, UTC)
