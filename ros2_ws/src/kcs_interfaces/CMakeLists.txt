cmake_minimum_required(VERSION 3.8)
project(kcs_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ShipState.msg"
  "msg/RudderCommand.msg"
  "msg/Wind.msg"
  "msg/Current.msg"
  "msg/SeaState.msg"
  "msg/GuidanceStatus.msg"
  "msg/WaypointPath.msg"
  "srv/Reset.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
