# Summary of one solve of the surveillance-evasion game.

uint8 STATUS_CONVERGED = 0      # both first-order residuals below tolerance
uint8 STATUS_LIMIT_CYCLE = 1    # best pair of an oscillating run (no stationary pair found)
uint8 STATUS_MAX_ROUNDS = 2     # round limit reached on every reinitialisation
uint8 STATUS_SOLVER_FAILED = 3  # IPOPT failed; the best valid pair found is returned
uint8 STATUS_INVALID_INPUT = 4  # the site or options were rejected; no plan

std_msgs/Header header
string plan_id
string site_hash
uint8 status
string status_text              # human-readable detail (e.g. which field was invalid)
float64 detection_probability   # P_d at the returned pair [-]
float64 cumulative_hazard       # J at the returned pair [-]
float64 attacker_residual       # KKT residual of the attacker at the pair [1/m]
float64 defender_residual       # projected-gradient residual of the defender at the pair [1/m]
uint32 rounds                   # bilevel rounds, all reinitialisations together
uint32 reinitializations        # random restarts used
float64 solve_time              # wall time of the solve [s]
float64 global_attacker_detection_probability  # P_d of the global (grid + NLP) attacker vs the placement [-]
float64 exploitability          # detection_probability - global_attacker_detection_probability [-] (>= 0 up to noise)
