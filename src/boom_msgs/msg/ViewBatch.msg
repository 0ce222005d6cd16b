# A batch of one topic's samples for the live view: what a node sends on <topic>/view
# (boom_sensors.ros_view). A sample is not the message but the numbers of it that the view
# shows (boom_sensors.decimation.VIEW_FIELDS), with the message's header stamp; the samples are
# decimated by stamp time and lie in stamp order. A batch covers one block of stamp time
# (VIEW_BATCH_S of boom_sensors.decimation, 0.2 s); a state change the view must show is sent
# at once.
std_msgs/Header header

# Type of the topic's messages the samples were taken from, e.g. "boom_msgs/msg/RollEstimate".
string msg_type

# The columns: field names of that type, "name[i]" for element i of an array field
# (NaN when the array was shorter).
string[] fields

# Header stamp of each sample, ns since the epoch of the graph's clock.
int64[] stamps_ns

# The samples' values in the fields' units (SI), row by row: len(stamps_ns) x len(fields).
float64[] values
