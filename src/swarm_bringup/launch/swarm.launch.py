"""Whole swarm for a native ROS 2 Jazzy install:

    ros2 launch swarm_bringup swarm.launch.py scenario:=/path/to/scenario2.yaml [rtf:=max|N]
        [stepping:=lockstep|free] [control_period:=0.1] [algorithm:=fovppso] [model:=fixed_wing]
        [record:=/path/to/bag]

Same node names, namespaces and parameter file as ``./scripts/swarm run``: world_sim, planner,
/uavN/agent for every UAV id of the scenario, and optionally the recorder (or ``ros2 bag record``).
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from world_sim.scenario import load_scenario


def _nodes(context, *args, **kwargs):
    share = Path(get_package_share_directory("swarm_bringup"))
    params = LaunchConfiguration("params").perform(context) or str(share / "config" / "swarm_params.yaml")
    formation = LaunchConfiguration("formation").perform(context) or str(share / "config" / "formation.yaml")
    scenario = LaunchConfiguration("scenario").perform(context) or str(share / "config" / "scenario2.yaml")
    uav_ids = [int(i) for i in load_scenario(scenario).uav_ids]
    record = LaunchConfiguration("record").perform(context)
    stepping = LaunchConfiguration("stepping").perform(context)
    rtf = LaunchConfiguration("rtf").perform(context)
    nodes = [
        Node(package="world_sim", executable="world_node", name="world_sim", output="screen",
             parameters=[params, {"scenario": scenario, "stepping": stepping,
                                  "control_period": float(LaunchConfiguration("control_period").perform(context)),
                                  "real_time_factor": 0.0 if rtf == "max" else float(rtf),
                                  "dynamics_model": LaunchConfiguration("model").perform(context)}]),
        Node(package="swarm_planner", executable="planner_node", name="planner", output="screen",
             parameters=[params, {"scenario": scenario, "stepping": stepping,
                                  "algorithm": LaunchConfiguration("algorithm").perform(context)}]),
    ]
    nodes += [Node(package="uav_agent", executable="agent_node", name="agent", namespace=f"uav{uav_id}",
                   output="screen",
                   parameters=[params, {"uav_id": uav_id, "formation_config": formation}])
              for uav_id in uav_ids]
    if record:
        nodes.append(Node(package="swarm_bringup", executable="recorder_node", name="recorder", output="screen",
                          parameters=[params, {"output": record}]))
    return nodes


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="", description="scenario YAML (default: scenario2)"),
        DeclareLaunchArgument("params", default_value="", description="ROS parameter file of all nodes"),
        DeclareLaunchArgument("formation", default_value="", description="formation/consensus configuration"),
        DeclareLaunchArgument("stepping", default_value="lockstep", description="lockstep | free"),
        DeclareLaunchArgument("control_period", default_value="0.1", description="lockstep control period, sim s"),
        DeclareLaunchArgument("rtf", default_value="max",
                              description="lockstep: speed cap N or max; free: the real-time factor (a number)"),
        DeclareLaunchArgument("algorithm", default_value="fovppso", description="fovppso | vppso | pso | straight"),
        DeclareLaunchArgument("model", default_value="fixed_wing", description="fixed_wing | double_integrator"),
        DeclareLaunchArgument("record", default_value="", description="bag folder to record to (empty: none)"),
        OpaqueFunction(function=_nodes),
    ])
