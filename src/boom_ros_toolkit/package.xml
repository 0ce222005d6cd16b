<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>boom_ros_toolkit</name>
  <version>0.1.0</version>
  <description>The ROS 2 toolkit every node of the boom stack builds on: parameter schemas and their rclpy glue, the node runner, the in-process bus, live-view copies, QoS, clock and stamps, lifecycle and message helpers.</description>
  <maintainer email="maintainers@example.com">Boom roll-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>boom_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
