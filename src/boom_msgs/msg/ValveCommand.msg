# Command to the proportional servo valve driving the roll cylinder.
std_msgs/Header header

# Valve input voltage [V]; positive extends the cylinder.
float64 voltage_v
# True when the controller output was clipped to the valve's voltage limits.
bool saturated
# False when the valve must be held closed (0 V), whatever voltage_v says.
bool enabled

# Link authentication (docs/SECURITY.md, boom_ros_toolkit.link_auth): the sender's sequence
# (its monotonic clock in ns, strictly increasing) and the 64-bit keyed BLAKE2b MAC, keyed
# with the installation's key, over the link's name, the sequence, header.stamp and the three
# fields above. Both 0 on a link without a key.
uint64 sequence
uint64 tag
