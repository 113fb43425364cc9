cmake_minimum_required(VERSION 3.19)
project(importance_msgs)

# Needed only with the PyPI wheels; harmless on a regular ROS install.
include(${CMAKE_CURRENT_SOURCE_DIR}/../cmake/ros_wheels_fix.cmake OPTIONAL)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ObjectImportance.msg"
  "msg/ObjectImportanceArray.msg"
  "msg/ImportanceAlert.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
