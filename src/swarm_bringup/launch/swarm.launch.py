"""The whole swarm under ``ros2 launch``, from the same run description as ``./scripts/swarm run``:

    ros2 launch swarm_bringup swarm.launch.py scenario:=/path/to/scenario.yaml [rtf:=max|N] [record:=DIR] ...
    ros2 launch swarm_bringup swarm.launch.py --show-args      # every option of `run`

The processes (world_sim, planner, the agents — per UAV or grouped with ``agents_per_process:=K`` —,
the run monitor, the optional recorder and Foxglove bridge), their parameters, namespaces and
environment come from ``swarm_bringup.run_setup.plan_run``, exactly as the launcher spawns them.
The run monitor writes ``OUT/summary.json`` (``out:=``, default ``results/run-<scenario>``) and the
launch shuts down when it exits, i.e. when the run is over. Another stack can include this file
with ``IncludeLaunchDescription`` and the same arguments.
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from swarm_bringup import CONFIG_DIR
from swarm_bringup.run_description import ProcessSpec
from swarm_bringup.run_options import OPTIONS, from_launch_arguments, launch_default
from swarm_bringup.run_setup import plan_run
from world_sim.scenario import load_scenario


def _node(spec: ProcessSpec) -> Node:
    """A launch_ros Node of one process of the run description (strings kept strings: no YAML guessing)."""
    values = {name: ParameterValue(value, value_type=str) if isinstance(value, str) else value
              for name, value in spec.parameters.items()}
    parameters = [str(spec.params_file), values] if spec.params_file is not None else [values]
    return Node(package=spec.package, executable=spec.executable, name=spec.node_name, namespace=spec.namespace,
                parameters=parameters, arguments=list(spec.arguments), additional_env=dict(spec.env),
                output="screen")


def _run(context, *args, **kwargs) -> list:
    values = {option.name: LaunchConfiguration(option.name).perform(context) for option in OPTIONS}
    scenario_path = LaunchConfiguration("scenario").perform(context) or str(CONFIG_DIR / "scenario2.yaml")
    options = from_launch_arguments(scenario_path, values)
    options.command_line = shlex.join(sys.argv)  # the ros2 launch command, which the bag records
    description = plan_run(load_scenario(options.scenario), options)
    monitor = _node(description.monitor)
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    speed = "max" if description.real_time_factor == 0 else f"{description.real_time_factor:g}"
    return [
        LogInfo(msg=f"swarm: scenario {description.scenario.name} ({description.scenario.n_uavs} UAVs) on "
                    f"ROS_DOMAIN_ID={domain}, {description.stepping} stepping, real-time factor {speed}; "
                    f"summary: {Path(description.monitor.parameters['summary'])}"),
        *(_node(spec) for spec in description.processes),
        monitor,
        RegisterEventHandler(OnProcessExit(target_action=monitor,
                                           on_exit=[Shutdown(reason="the run is over (run monitor exited)")])),
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="", description="scenario YAML (default: scenario2)"),
        *(DeclareLaunchArgument(option.name, default_value=launch_default(option), description=option.help)
          for option in OPTIONS),
        OpaqueFunction(function=_run),
    ])
