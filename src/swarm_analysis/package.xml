<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_analysis</name>
  <version>0.1.0</version>
  <description>Analysis of UAV swarm runs and optimizers: reports and figures from recorded bags, the demo, the Table 1 (F1-F13) and Table 6 (path planning) campaigns, and every benchmark (optimizers, throughput, planner, runtime, degradation).</description>
  <maintainer email="swarm@example.org">UAV swarm team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>swarm_msgs</exec_depend>
  <exec_depend>swarm_bringup</exec_depend>
  <exec_depend>swarm_planner</exec_depend>
  <exec_depend>uav_agent</exec_depend>
  <exec_depend>world_sim</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
