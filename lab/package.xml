<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>importance_lab</name>
  <version>0.1.0</version>
  <description>The offline lab of importance_node: SUMO scene generation with simulated LiDAR and virtual annotators, evaluation and calibration on labelled bags, HOIST conversion, DDS player/recorder and benchmarks (the `importance` command).</description>
  <maintainer email="importance-node@example.org">importance_node developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>importance_node</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>importance_msgs</exec_depend>
  <exec_depend>derived_object_msgs</exec_depend>
  <exec_depend>vision_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- SUMO (eclipse-sumo, libsumo), Ray, Playwright, rosbags and mcap have no rosdep key
       in ros/rosdistro: they are installed by pip from requirements/ (README). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
