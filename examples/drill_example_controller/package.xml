<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>drill_example_controller</name>
  <version>0.1.0</version>
  <description>A controller node of the user's own, written from docs/controller_contract.md alone: it uses nothing of the simulator but its messages. With broken variants that the conformance check must catch.</description>
  <maintainer email="drill-sim@example.org">drill-sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>drill_msgs</depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
