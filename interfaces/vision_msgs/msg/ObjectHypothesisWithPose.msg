# A class hypothesis with the pose of the object under that hypothesis.
ObjectHypothesis hypothesis
geometry_msgs/PoseWithCovariance pose
