# A batch of one topic's messages for the live view: what a node sends on <topic>/view
# (boom_sensors.ros_view). Each sample is one message of the topic, decimated by stamp time,
# CDR-serialized with its 4-byte encapsulation header (as rclpy.serialization.serialize_message
# writes it); the samples lie back to back in stamp order. A batch covers one block of stamp
# time (VIEW_BATCH_S of boom_sensors.decimation, 0.2 s); a state change the view must show is
# sent at once.
std_msgs/Header header

# Type of the samples, e.g. "boom_msgs/msg/RollEstimate".
string msg_type

# Byte length of each sample in data, in order.
uint32[] sizes

# The samples' CDR bytes, back to back.
uint8[] data
