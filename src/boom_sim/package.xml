<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>boom_sim</name>
  <version>0.1.0</version>
  <description>The offline simulator boom-sim: the closed loop of plant, estimator, guards, controller and valve logic without ROS, the vectorised batch, calibration, identification and the paper's tables.</description>
  <maintainer email="maintainers@example.com">Boom roll-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>boom_arc_controller</exec_depend>
  <exec_depend>boom_drivers</exec_depend>
  <exec_depend>boom_model</exec_depend>
  <exec_depend>boom_plant_sim</exec_depend>
  <exec_depend>boom_ros_toolkit</exec_depend>
  <exec_depend>boom_sensors</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
