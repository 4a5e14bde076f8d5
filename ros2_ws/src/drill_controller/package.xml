<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drill_controller</name>
  <version>0.1.0</version>
  <description>Drill-string controllers: sliding-mode (SMC I, II, III), the reference-[5] baseline, industrial PI / SoftTorque / Z-Torque (ROS 2 nodes + ROS-free laws).</description>
  <maintainer email="drill-sim@example.org">drill-sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>rcl_interfaces</depend>
  <depend>drill_plant</depend>
  <depend>drill_msgs</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <exec_depend>python3-scipy</exec_depend>  <!-- the observer: exact discretisation (observer.py) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
