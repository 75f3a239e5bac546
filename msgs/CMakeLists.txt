cmake_minimum_required(VERSION 3.8)
project(cpr_msgs)

# ROS 2 interface package of the CPR robot. The Rust crate in this folder
# (Cargo.toml, src/, std/, examples/, tests/) is not part of this build: std/ holds
# copies of the standard ROS 2 definitions for the Rust types' MCAP schemas and type
# hashes only.

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TaskSetpoint.msg"
  "msg/JointSetpoint.msg"
  "msg/ControllerState.msg"
  "msg/CprStatus.msg"
  "srv/SetMode.srv"
  "action/Compress.action"
  DEPENDENCIES action_msgs builtin_interfaces geometry_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
