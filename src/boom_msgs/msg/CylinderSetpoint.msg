# Reference trajectory for the roll actuator (hydraulic cylinder) rod.
# Position is the rod extension from its mid-stroke reference, positive extending.
std_msgs/Header header

# Rod position [m].
float64 position_m
# Rod velocity [m/s].
float64 velocity_m_s
# Rod acceleration [m/s^2].
float64 acceleration_m_s2
# Rod jerk [m/s^3].
float64 jerk_m_s3

# False: hold. The controller nulls the valve and keeps integrators and adaptation frozen
# (no valid roll estimate, or the setpoint generator is re-engaging).
bool valid
