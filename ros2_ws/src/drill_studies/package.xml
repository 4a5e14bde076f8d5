<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drill_studies</name>
  <version>0.1.0</version>
  <description>Studies of the drill-string simulator: atlas, paper reproduction, robustness, strings, benchmarks, reliability.</description>
  <maintainer email="drill-sim@example.org">drill-sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>drill_msgs</depend>
  <depend>drill_plant</depend>
  <depend>drill_controller</depend>
  <depend>drill_tools</depend>
  <depend>drill_bringup</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
