# Objects of one frame, as published by the CARLA ROS bridge on /carla/ego_vehicle/objects.
std_msgs/Header header
Object[] objects
