# Internal state of the roll controller, for monitoring and logging.
std_msgs/Header header

# Active control law: "arc" (adaptive robust control), "pi", or "passive".
string controller
string CONTROLLER_ARC = "arc"
string CONTROLLER_PI = "pi"
string CONTROLLER_PASSIVE = "passive"

# Operating mode: "active" (the law drives the valve), "hold" (valve null: stale or invalid
# input) or "monitor" (valve null: the valve driver does not apply the commands).
string mode
string MODE_ACTIVE = "active"
string MODE_HOLD = "hold"
string MODE_MONITOR = "monitor"

# Backstepping error states of the ARC design:
# z1: rod position tracking error [m].
float64 z1_m
# z2: velocity-level error [m/s].
float64 z2_m_s
# z3: error of the scaled load pressure x3 = A P_L / m, an acceleration [m/s^2].
float64 z3

# ARC parameter estimates, in this order: B/m [1/s], A_f/m [m/s^2], d_n [m/s^2],
# C_t [m^3/(s Pa)] (docs/ARC.md). Empty for "pi" and "passive".
float64[] theta_hat

# The law's valve command, after saturation [V]. While holding: what the law would command
# now (evaluated without advancing it); the valve gets 0 V.
float64 control_v

# True while the controller holds (valve null): stale or invalid setpoint or state, the
# valve driver not applying its commands (disabled, watchdog, override, monitor-only).
bool holding
# Why it holds ("" when not holding).
string hold_reason
