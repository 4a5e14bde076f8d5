<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drill_tools</name>
  <version>0.1.0</version>
  <description>Run tools of the drill-string simulator: MCAP recorder, replay, reports, bag recovery, live view.</description>
  <maintainer email="drill-sim@example.org">drill-sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>std_srvs</depend>
  <depend>rcl_interfaces</depend>
  <depend>drill_msgs</depend>
  <depend>drill_plant</depend>
  <depend>drill_controller</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
