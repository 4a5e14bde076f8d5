cmake_minimum_required(VERSION 3.8)
project(drill_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DrillState.msg"
  "msg/TorqueCommand.msg"
  "msg/RunStatus.msg"
  "msg/RecorderStatus.msg"
  "msg/SurfaceMeasurement.msg"
  "msg/TelemetryFrame.msg"
  "msg/EstimateUncertainty.msg"
  "srv/SwitchController.srv"
  "srv/SetWeightOnBit.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
