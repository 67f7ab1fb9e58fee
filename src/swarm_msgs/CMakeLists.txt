cmake_minimum_required(VERSION 3.8)
project(swarm_msgs)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/UavState.msg"
  "msg/SwarmState.msg"
  "msg/SwarmCommand.msg"
  "msg/FormationStatusArray.msg"
  "msg/PathCost.msg"
  "msg/SwarmPlan.msg"
  "msg/PlannerProgress.msg"
  "msg/CylinderObstacle.msg"
  "msg/DynamicObstacle.msg"
  "msg/ObstacleSet.msg"
  "msg/FormationStatus.msg"
  "msg/SwarmEvent.msg"
  "msg/PlannerSync.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs nav_msgs
)

# Topic names and QoS (swarm_topics) and the node conventions: parameters, process lifecycle (swarm_node).
ament_python_install_package(swarm_topics)
ament_python_install_package(swarm_node)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
