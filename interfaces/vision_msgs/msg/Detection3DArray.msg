# A list of 3D detections (vision_msgs 4.1.1).
std_msgs/Header header
Detection3D[] detections
