# Importance of one surrounding object for the ego's driving, with the reason behind it.

# Object classes.
uint8 CLASS_UNKNOWN=0
uint8 CLASS_VEHICLE=1
uint8 CLASS_PEDESTRIAN=2
uint8 CLASS_CYCLIST=3

# Which counterfactual produced the score.
uint8 CAUSE_NONE=0
uint8 CAUSE_REMOVAL=1
uint8 CAUSE_OBJECT_FORECAST=2
uint8 CAUSE_OBJECT_HARD_STOP=3
uint8 CAUSE_OBJECT_SPEED_UP=4
uint8 CAUSE_OBJECT_LANE_CHANGE_LEFT=5
uint8 CAUSE_OBJECT_LANE_CHANGE_RIGHT=6
uint8 CAUSE_EGO_HARD_STOP=7
uint8 CAUSE_EGO_SPEED_UP=8
uint8 CAUSE_EGO_LANE_CHANGE_LEFT=9
uint8 CAUSE_EGO_LANE_CHANGE_RIGHT=10
uint8 CAUSE_PROXIMITY=11
# The road relation (no counterfactual conflict): on the ego's route ahead (any lane),
# oncoming on it, or entering it at a junction the route crosses.
uint8 CAUSE_ROUTE_AHEAD=12
uint8 CAUSE_ROUTE_ONCOMING=13
uint8 CAUSE_ROUTE_ENTERING=14

# The input's object id as a string: uint32 ids in decimal, UUIDs as 32 hex digits,
# string ids unchanged.
string id

# One of the CLASS_* constants.
uint8 object_class

# The object's 3D box in the frame of the enclosing array's header (the ego frame):
# pose = box centre [m] and orientation; size = full length (x), width (y), height (z) [m].
geometry_msgs/Pose pose
geometry_msgs/Vector3 size

# Importance in [0, 1]: max of the normalized removal and perturbation scores (or the
# proximity score for pedestrians, by configuration).
float32 importance

# True when importance >= the enclosing array's threshold.
bool important

# Normalized removal score in [0, 1]: how much the ego plan changes without this object.
float32 removal_score

# Normalized perturbation score in [0, 1]: how early a perturbed future conflicts.
float32 perturbation_score

# One of the CAUSE_* constants.
uint8 cause

# Predicted time from the sensor stamp to the conflict behind the score [s]: finite only
# when cause is a perturbation (CAUSE_OBJECT_* or CAUSE_EGO_*) whose perturbed future
# conflicts with the ego; NaN otherwise (CAUSE_NONE, CAUSE_REMOVAL, CAUSE_PROXIMITY,
# CAUSE_ROUTE_*).
float32 time_to_conflict

# Seconds since perception last listed this object: 0 for an object of the input object
# list; > 0 for a coasted track (the estimator's tracking.coast_s), kept while missing
# from the list for a short while: its pose is predicted from its last velocity (heading
# kept) and it owns no LiDAR points (removal_score 0).
float32 unseen_s
