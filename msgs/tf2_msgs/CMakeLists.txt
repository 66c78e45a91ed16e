# tf2_msgs/msg/TFMessage only (the message of /tf and /tf_static): the ROS 2
# Jazzy package is not among the PyPI wheels, so the tests build this one
# message from its .msg file (scripts/build-interfaces.sh), as they build
# ftc_interfaces. A ROS install's own tf2_msgs replaces it.
cmake_minimum_required(VERSION 3.10)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
