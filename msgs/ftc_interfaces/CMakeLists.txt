cmake_minimum_required(VERSION 3.10)
project(ftc_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ActivePolicy.msg"
  "msg/EpisodeStatus.msg"
  "msg/FaultStatus.msg"
  "msg/TrainingProgress.msg"
  "srv/InjectFault.srv"
  "srv/LoadScenario.srv"
  "srv/ResetEpisode.srv"
  "srv/SwapPolicy.srv"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
