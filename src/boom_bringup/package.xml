<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>boom_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the boom graph: the node registry, boom_graph (one process or one per node, lockstep or real time), replay testing through the real nodes, boom-bag, the parameter tables and the config files (share/boom_bringup/config).</description>
  <maintainer email="maintainers@example.com">Boom roll-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>boom_arc_controller</exec_depend>
  <exec_depend>boom_drivers</exec_depend>
  <exec_depend>boom_msgs</exec_depend>
  <exec_depend>boom_plant_sim</exec_depend>
  <exec_depend>boom_ros_toolkit</exec_depend>
  <exec_depend>boom_sensors</exec_depend>
  <exec_depend>boom_sim</exec_depend>
  <exec_depend>boom_tools</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
