<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>autoware_perception_msgs</name>
  <version>1.12.0</version>
  <description>Re-declaration of autoware_perception_msgs 1.12.0 (TrackedObjects and the types it uses: TrackedObject, TrackedObjectKinematics, ObjectClassification, Shape; identical fields, constants and RIHS01 hashes) for machines where the real package is not installable. Build it only where ros-jazzy-autoware-perception-msgs is not installed.</description>
  <maintainer email="importance-node@example.org">importance_node developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>unique_identifier_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
