# Measured (or simulated) state of the roll actuator (hydraulic cylinder).
# Position is the rod extension from its mid-stroke reference, positive extending.
std_msgs/Header header

# Rod position [m].
float64 position_m
# Rod velocity [m/s]; NaN when the position sensor gives no velocity (the controller
# estimates it).
float64 velocity_m_s
# Pressure in chamber A (extends the rod) [Pa].
float64 pressure_a_pa
# Pressure in chamber B [Pa].
float64 pressure_b_pa
# Load pressure p_A - p_B of the double-rod cylinder [Pa].
float64 load_pressure_pa

# Link authentication (docs/SECURITY.md, boom_ros_toolkit.link_auth): the sender's sequence
# (its monotonic clock in ns, strictly increasing) and the 64-bit keyed BLAKE2b MAC, keyed
# with the installation's key, over the link's name, the sequence, header.stamp and every field
# above. Both 0 on a link without a key.
uint64 sequence
uint64 tag
