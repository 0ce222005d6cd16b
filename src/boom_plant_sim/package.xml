<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>boom_plant_sim</name>
  <version>0.1.0</version>
  <description>The simulated rig: valve-controlled cylinder, compliant pendulum suspension and boom, 6-DOF motion platform, sensors, scenarios; the plant_sim node.</description>
  <maintainer email="maintainers@example.com">Boom roll-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>boom_model</exec_depend>
  <exec_depend>boom_msgs</exec_depend>
  <exec_depend>boom_ros_toolkit</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
