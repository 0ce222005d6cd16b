<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>boom_sensors</name>
  <version>0.1.0</version>
  <description>Boom roll to the target from N >= 2 height sensors (paper eq. 1, least squares) with per-sensor health; the roll_estimator node.</description>
  <maintainer email="maintainers@example.com">Boom roll-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>boom_msgs</exec_depend>
  <exec_depend>boom_ros_toolkit</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
