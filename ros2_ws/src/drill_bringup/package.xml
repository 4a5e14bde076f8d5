<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drill_bringup</name>
  <version>0.1.0</version>
  <description>Bringup of the drill-string simulator: launch file, configuration, scenarios and the scenario runner.</description>
  <maintainer email="drill-sim@example.org">drill-sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>drill_msgs</depend>
  <depend>drill_plant</depend>
  <depend>drill_controller</depend>
  <depend>drill_tools</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
