cmake_minimum_required(VERSION 3.19)
project(autoware_perception_msgs)

# Needed only with the PyPI wheels; harmless on a regular ROS install.
include(${CMAKE_CURRENT_SOURCE_DIR}/../cmake/ros_wheels_fix.cmake OPTIONAL)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(unique_identifier_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ObjectClassification.msg" "msg/Shape.msg" "msg/TrackedObjectKinematics.msg" "msg/TrackedObject.msg" "msg/TrackedObjects.msg"
  DEPENDENCIES std_msgs geometry_msgs unique_identifier_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
