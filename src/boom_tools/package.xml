<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>boom_tools</name>
  <version>0.1.0</version>
  <description>Recording (rosbag2 via rosbags), replay and replay comparison, analysis reports (boom-report) and the live rerun view of the boom graph.</description>
  <maintainer email="maintainers@example.com">Boom roll-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>boom_model</exec_depend>
  <exec_depend>boom_msgs</exec_depend>
  <exec_depend>boom_plant_sim</exec_depend>
  <exec_depend>boom_ros_toolkit</exec_depend>
  <exec_depend>boom_sim</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
