cmake_minimum_required(VERSION 3.8)
project(gravbal_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BalanceTorque.msg"
  "srv/EvaluatePosture.srv"
  "srv/DesignBalancer.srv"
  "srv/EvaluateWorkspace.srv"
  "srv/ProjectServiceLife.srv"
  "action/SweepDesigns.action"
  "action/MapWorkspace.action"
  "action/EvaluateTrajectory.action"
  DEPENDENCIES std_msgs geometry_msgs action_msgs trajectory_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
