# Importance of every object of one estimator tick.

# stamp = stamp of the LiDAR sweep the result was computed from;
# frame_id = the ego frame (x forward, y left, z up), in which every box is given.
std_msgs/Header header

# Importance at or above which an object is flagged important, in [0, 1].
float32 threshold

# Every object of the tick, in the order of the input.
ObjectImportance[] objects
