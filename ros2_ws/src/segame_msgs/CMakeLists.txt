cmake_minimum_required(VERSION 3.8)
project(segame_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/SensorSpec.msg"
  "msg/PanSchedule.msg"
  "msg/SensorMount.msg"
  "msg/SensorMountArray.msg"
  "msg/AttackerPath.msg"
  "msg/SolutionSummary.msg"
  "msg/PtzState.msg"
  "msg/Sighting.msg"
  "msg/SightingArray.msg"
  "msg/CameraTruth.msg"
  "msg/FusedTrack.msg"
  "msg/FusedTrackArray.msg"
  "srv/SolveSite.srv"
  "srv/EvaluatePlacement.srv"
  "srv/RedteamAbort.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
