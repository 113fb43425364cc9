# One 3D detection: class hypotheses, a box and a tracking id (vision_msgs 4.1.1).
std_msgs/Header header

# Class probabilities; classes not listed have probability 0.
ObjectHypothesisWithPose[] results

# The 3D box of the detection, in header.frame_id.
BoundingBox3D bbox

# Tracking id, the same for the same object across messages; may be empty.
string id
