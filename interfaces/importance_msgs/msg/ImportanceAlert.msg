# The driver alert of one tick, derived from the estimator's ObjectImportanceArray by the
# alert node (importance_node alert): the most urgent object, or why there is none.

# Alert levels, in rising urgency. STALE is not "all clear": the estimator's output has
# stopped (or was never received), so nothing is known about the surroundings.
uint8 LEVEL_NONE=0
uint8 LEVEL_ADVISORY=1
uint8 LEVEL_CAUTION=2
uint8 LEVEL_WARNING=3
uint8 LEVEL_STALE=4

# stamp = stamp of the estimator tick the alert was derived from (for STALE: the last
# tick received, or zero when none came); frame_id = that tick's ego frame.
std_msgs/Header header

# One of the LEVEL_* constants.
uint8 level

# The object the alert is about (ObjectImportance.id); '' for NONE and STALE.
string object_id

# ObjectImportance CLASS_* and CAUSE_* constants of that object (0 when no object).
uint8 object_class
uint8 cause

# Time to the conflict behind the object's score [s]; NaN when the cause has none.
float32 time_to_conflict

# Object box centre in the ego frame (x forward, y left): distance [m] from the ego
# origin and bearing [rad] = atan2(y, x), positive to the left; NaN when no object.
float32 distance
float32 bearing

# Importance of the object in [0, 1] (0 when no object).
float32 importance

# Short human-readable text for a display or speech, e.g.
# "WARNING: pedestrian ahead-left 12 m, hard stop in 1.5 s".
string text
