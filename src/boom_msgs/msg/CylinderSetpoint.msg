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

# Link authentication (docs/SECURITY.md, boom_ros_toolkit.link_auth): the sender's sequence
# (its monotonic clock in ns, strictly increasing) and the 64-bit keyed BLAKE2b MAC, keyed
# with the installation's key, over the link's name, the sequence, header.stamp and every field
# above. Both 0 on a link without a key.
uint64 sequence
uint64 tag
