# Physical and model parameters of one sensor (identical within a sensor type).
# SI units and radians throughout (REP 103).

uint8 KIND_DIRECTIONAL = 0   # pans in a triangular sweep, limited field of view
uint8 KIND_OMNI = 1          # sees all bearings (Psi = 1)

uint8 kind
float64 fov                  # full field-of-view angle theta [rad]; ignored for omni
float64 range                # nominal range R [m]: distance at which the decay D falls to decay_at_range
float64 decay_at_range       # D(R) / D(0) before the bias, in (0, 1) [-]; sets alpha = (1/q - 1) / R^2
float64 alpha                # distance scaling alpha [1/m^2] (derived from range and decay_at_range)
float64 sigma                # minimal detection bias sigma [-]
float64 peak_detection       # p0: per-step detection probability at the sensor's centreline, zero distance [-]
float64 fov_sharpness        # sigmoid sharpness c of Psi [-] (Psi at the centreline = 1/(1+exp(-c (1 - cos(fov/2)))))
