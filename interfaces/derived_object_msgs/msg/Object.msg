# One tracked or detected object. Field list of derived_object_msgs 4.0.0 (astuff).
std_msgs/Header header

# Unique id of the object across frames.
uint32 id

# DETECTED: seen in at least one frame, only pose and shape are trustworthy.
# TRACKED: correlated over frames, twist and accel are valid too.
uint8 OBJECT_DETECTED=0
uint8 OBJECT_TRACKED=1
uint8 detection_level

# Whether classification below is meaningful.
bool object_classified

# Pose of the object in header.frame_id (CARLA: the bottom centre of the box).
geometry_msgs/Pose pose
# Velocity (CARLA: linear part in the map frame).
geometry_msgs/Twist twist
geometry_msgs/Accel accel

# Optional outline of the object.
geometry_msgs/Polygon polygon

# Shape; for a BOX, dimensions are full length, width, height [m].
shape_msgs/SolidPrimitive shape

uint8 CLASSIFICATION_UNKNOWN=0
uint8 CLASSIFICATION_UNKNOWN_SMALL=1
uint8 CLASSIFICATION_UNKNOWN_MEDIUM=2
uint8 CLASSIFICATION_UNKNOWN_BIG=3
uint8 CLASSIFICATION_PEDESTRIAN=4
uint8 CLASSIFICATION_BIKE=5
uint8 CLASSIFICATION_CAR=6
uint8 CLASSIFICATION_TRUCK=7
uint8 CLASSIFICATION_MOTORCYCLE=8
uint8 CLASSIFICATION_OTHER_VEHICLE=9
uint8 CLASSIFICATION_BARRIER=10
uint8 CLASSIFICATION_SIGN=11
uint8 classification

# Confidence of the classification, 0..255.
uint8 classification_certainty

# Number of frames the object has carried this classification.
uint32 classification_age
