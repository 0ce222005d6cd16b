# Boom roll estimate from the height sensors along the boom.
# Frames follow REP-103 (x forward, y left, z up). Roll is positive about +x
# (right-hand rule): a positive roll raises the left (+y) wing tip.
std_msgs/Header header

# Boom roll relative to the target surface (crop canopy or ground) [rad].
float64 roll_rad
# Time derivative of roll_rad [rad/s].
float64 roll_rate_rad_s

# Measured height of each sensor above the target surface [m]; same order and
# length as sensor_positions_m and sensor_valid.
float64[] heights_m
# Lateral position of each sensor from the boom centre [m], +y left.
float64[] sensor_positions_m
# True where the sensor's reading was used for the estimate.
bool[] sensor_valid

# True when roll_rad and roll_rate_rad_s are usable.
bool valid

# Health of each sensor, same order as heights_m (the commercial systems' fault classes).
uint8[] sensor_status
uint8 SENSOR_OK = 0
uint8 SENSOR_NO_COMMUNICATION = 1   # no message within the sensor timeout
uint8 SENSOR_NO_READING = 2         # a message without a reading (no echo: +Inf, NaN)
uint8 SENSOR_OUT_OF_RANGE = 3       # outside the sensor's [min_range, max_range]
uint8 SENSOR_STUCK = 4              # the same reading for longer than allowed
uint8 SENSOR_SPIKE = 5              # an outlier against the others and its own history
uint8 SENSOR_INVALID = 6            # malformed: wrong frame id, stamp in the future or past

# Time for which roll_rad has been held at the last good value [s]; 0 when fresh.
float64 held_for_s

# Link authentication (docs/SECURITY.md, boom_ros_toolkit.link_auth): the sender's sequence
# (its monotonic clock in ns, strictly increasing) and the 64-bit keyed BLAKE2b MAC, keyed
# with the installation's key, over the link's name, the sequence, header.stamp and every field
# above. Both 0 on a link without a key.
uint64 sequence
uint64 tag
