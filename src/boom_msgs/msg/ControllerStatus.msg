# Internal state of the roll controller, for monitoring and logging.
std_msgs/Header header

# Active control law: "arc" (adaptive robust control), "pi", or "passive".
string controller
string CONTROLLER_ARC = "arc"
string CONTROLLER_PI = "pi"
string CONTROLLER_PASSIVE = "passive"

# Operating mode of the controller (e.g. "running", "disabled", "fault").
string mode

# Backstepping error states of the ARC design:
# z1: rod position tracking error [m].
float64 z1_m
# z2: velocity-level error [m/s].
float64 z2_m_s
# z3: pressure/force-level error (scaled by the design, unit as in the design).
float64 z3

# Current estimates of the adapted parameters (order and units defined by the controller).
float64[] theta_hat

# Control output before saturation [V].
float64 control_v

# True while the controller holds (valve null): stale or invalid setpoint or state, the
# valve driver not applying its commands (disabled, watchdog, override, monitor-only).
bool holding
# Why it holds ("" when not holding).
string hold_reason
