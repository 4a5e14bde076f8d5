<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drill_plant</name>
  <version>0.1.0</version>
  <description>Lumped-parameter drill-string plant with exact stick/slip friction (ROS 2 node + ROS-free core).</description>
  <maintainer email="drill-sim@example.org">drill-sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>rcl_interfaces</depend>
  <depend>drill_msgs</depend>
  <build_depend>python3-dev</build_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <exec_depend>python3-scipy</exec_depend>  <!-- field strings: torsional modes (strings.py) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
