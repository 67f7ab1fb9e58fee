"""The processes of a run, described once: (scenario, options) -> every process with its parameters.

:func:`describe_run` is a pure function (no rclpy, no files written): it returns a
:class:`RunDescription` — the world, the planner, the agents (one per process, or groups of K),
the run monitor, the optional recorder and Foxglove bridge, each a :class:`ProcessSpec` with its
package, executable, node name, namespace, parameters (on top of the parameter file), extra
arguments, environment additions (discovery) and stop order — plus the run's derived settings
(timeout, real-time factor, formation, output folder). ``swarm run`` (swarm_bringup.launcher)
spawns these specs, ``swarm.launch.py`` turns them into ``launch_ros`` Nodes, and the tests and
benchmarks start runs from them, so none of them spells out the node graph itself.

Choices written down here:

* Grouped agent processes get no node-name remap: ``__node`` would rename every node of the process.
* The launcher runs the monitor inside its own process (it also watches the children); under
  ``ros2 launch`` it is the ``run_monitor`` node, whose exit shuts the launch down. Both write the
  same summary.json.
* The world and the planner are plain nodes, not managed (lifecycle) nodes: their start-up is a
  data-driven sequence in simulated time (the plan, every agent's first command, the awaited
  subscribers; world_sim's start-up class), which lifecycle transitions triggered from outside would
  only duplicate; ``ros2 lifecycle`` has nothing to drive in a simulation that starts itself.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swarm_bringup import CONFIG_DIR
from swarm_bringup.run_options import NODE_KINDS
from uav_agent.agent_parameters import VEHICLE_PARAMETERS
from world_sim.scenario import Scenario

DEFAULT_FORMATION = CONFIG_DIR / "formation.yaml"
MONITOR_NODE = "swarm_monitor"
FREE_REAL_TIME_FACTOR = 20.0  # free stepping's speed when --rtf is not given (lockstep: 0 = as fast as possible)
STOP_ORDER = ("agent", "planner", "world_sim", "observers")  # SIGINT in this order: commands stop first


class RunError(ValueError):
    """Options that cannot describe a run (the message names the option and the constraint)."""


@dataclass(frozen=True)
class ProcessSpec:
    """One OS process of a run: what ``ros2 run``/``launch_ros.actions.Node`` needs, and the launcher too."""

    name: str  # the process's name in logs and messages: world_sim, planner, agent3, agents0-9, recorder
    package: str
    executable: str  # console script (ros2 run, launch_ros)
    module: str  # ``python -m`` module (the launcher)
    node_name: str | None  # None: the process names its nodes itself (grouped agents)
    namespace: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)  # on top of the parameter file
    params_file: Path | None = None
    arguments: tuple[str, ...] = ()  # before --ros-args
    env: dict[str, str] = field(default_factory=dict)  # additions to the caller's environment
    stop_group: str = "observers"  # one of STOP_ORDER

    def ros_arguments(self) -> list[str]:
        """``--ros-args`` as ``ros2 run`` takes them (what ``launch_ros`` passes, with the parameters inline)."""
        result = ["--ros-args"]
        if self.node_name:
            result += ["-r", f"__node:={self.node_name}"]
        if self.namespace:
            result += ["-r", f"__ns:={self.namespace}"]
        if self.params_file is not None:
            result += ["--params-file", str(self.params_file)]
        for name, value in self.parameters.items():
            result += ["-p", f"{name}:={parameter_text(value)}"]
        return result

    def command(self, python: str) -> list[str]:
        """The argv that starts this process with ``python -m``."""
        return [python, "-m", self.module, *self.arguments, *self.ros_arguments()]


@dataclass(frozen=True)
class RunDescription:
    """Everything that starts one run."""

    scenario: Scenario
    scenario_path: Path
    out: Path
    processes: tuple[ProcessSpec, ...]
    monitor: ProcessSpec  # run in the launcher's process by ``swarm run``, as a node under ``ros2 launch``
    timeout: float  # simulated s
    real_time_factor: float  # 0: as fast as the nodes allow (lockstep)
    stepping: str
    formation: Path  # the formation file the agents read (written by prepare_formation when derived)
    derive_formation: bool  # the formation is derived from the scenario (uav_agent.derived_formation)
    batched: bool  # agents on /swarm/states, /swarm/commands, /swarm/formation_status
    env: dict[str, str]  # discovery settings every process gets

    def spec(self, name: str) -> ProcessSpec:
        return next(p for p in (*self.processes, self.monitor) if p.name == name)

    def stop_groups(self) -> list[list[str]]:
        """Process names in stop order (the launcher stops each group, then the next)."""
        return [[p.name for p in self.processes if p.stop_group == group] for group in STOP_ORDER]


def parameter_text(value: Any) -> str:
    """A parameter value as ``-p name:=TEXT`` (rcl parses TEXT as YAML: the same typed value comes back)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, list | tuple):
        return "[" + ",".join(parameter_text(item) for item in value) + "]"
    text = str(value)
    return text if isinstance(value, int) or yaml.safe_load(text) == text else json.dumps(text)


def node_overrides(settings: list[str]) -> dict[str, dict[str, Any]]:
    """Parse ``--set NODE:NAME:=VALUE`` into per-node-kind parameters (values typed as rcl would read them)."""
    result: dict[str, dict[str, Any]] = {}
    for item in settings:
        node, _, assignment = item.partition(":")
        name, _, text = assignment.partition(":=")
        if node not in NODE_KINDS or not name or ":=" not in assignment:
            raise RunError(f"--set {item!r}: expected NODE:NAME:=VALUE with NODE one of {', '.join(NODE_KINDS)}")
        result.setdefault(node, {})[name] = yaml.safe_load(text) if text else ""
    return result


def default_timeout(scenario: Scenario) -> float:
    """Simulated seconds before a run gives up: 2.5 x the slowest straight flight + 60 s."""
    distance = np.linalg.norm(scenario.goals - scenario.starts, axis=1).max()
    return 2.5 * float(distance) / scenario.cruise_speed + 60.0


def run_out_dir(scenario: Scenario, args: argparse.Namespace) -> Path:
    """Where summary.json, logs and the formation go: --out, else the --record folder, else results/run-NAME."""
    return Path(args.out or args.record or Path("results") / f"run-{scenario.name}")


def agent_groups(uav_ids: list[int], per_process: int) -> list[list[int]]:
    """The UAV ids of each agent process, in scenario order."""
    return [uav_ids[first:first + per_process] for first in range(0, len(uav_ids), per_process)]


def discovery_env(multi_host: bool, server: str | None) -> dict[str, str]:
    """Discovery settings of every process: localhost or subnet; a Discovery Server's address if any."""
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET" if multi_host else "LOCALHOST"}
    if server:
        env["ROS_DISCOVERY_SERVER"] = server
    return env


def describe_run(scenario: Scenario, scenario_path: Path, args: argparse.Namespace,
                 formation_fits: bool, discovery_server: str | None = None) -> RunDescription:
    """The processes of one run of ``scenario`` with the options ``args`` (swarm_bringup.run_options).

    ``formation_fits``: config/formation.yaml has one graph node per UAV id of the scenario (else the
    formation is derived, unless ``--formation`` names one). ``discovery_server``: ADDRESS:PORT of a
    running Fast DDS Discovery Server every node becomes a client of.
    """
    if args.stepping == "free" and args.rtf == 0:
        raise RunError("--rtf max needs --stepping lockstep (free stepping runs at a set real-time factor)")
    rtf = args.rtf if args.rtf is not None else (0.0 if args.stepping == "lockstep" else FREE_REAL_TIME_FACTOR)
    overrides = node_overrides(args.set)
    out = run_out_dir(scenario, args)
    derive = args.formation is None and not formation_fits
    formation = (out / "formation.yaml" if derive else Path(args.formation or DEFAULT_FORMATION)).resolve()
    timeout = args.timeout or default_timeout(scenario)
    params = Path(args.params).resolve()
    env = discovery_env(args.multi_host, discovery_server)
    observer_env = {**env, "ROS_SUPER_CLIENT": "TRUE"} if discovery_server else env
    scenario_file = str(scenario_path.resolve())
    common = {"scenario": scenario_file, "stepping": args.stepping}

    world: dict[str, Any] = {**common, "real_time_factor": float(rtf), "end_time": float(timeout),
                             "start_after_subscribers": [MONITOR_NODE, *(["recorder"] if args.record else [])]}
    if args.control_period is not None:
        world["control_period"] = float(args.control_period)
    if args.model:
        world["dynamics_model"] = args.model
    world["allow_infeasible"] = bool(args.allow_infeasible)
    world["run_record"] = json.dumps({"command": args.command_line,
                                      "settings": json.loads(run_context(args, rtf, scenario_path))})
    planner: dict[str, Any] = dict(common)
    if args.algorithm:
        planner["algorithm"] = args.algorithm
    if args.seed is not None:
        planner["seed"] = int(args.seed)

    processes: list[ProcessSpec] = []
    if args.record:
        processes.append(ProcessSpec(
            "recorder", "swarm_bringup", "recorder_node", "swarm_bringup.recorder_node", "recorder",
            parameters={"output": str((Path(args.record) / "bag").resolve()), **overrides.get("recorder", {})},
            params_file=params, env=observer_env))
    if args.foxglove is not None:  # before the world, so that a viewer sees the run from its first instant
        processes.append(ProcessSpec(
            "foxglove_bridge", "swarm_bringup", "foxglove_bridge", "swarm_bringup.foxglove_bridge", "foxglove_bridge",
            parameters={"port": int(args.foxglove), **overrides.get("foxglove_bridge", {})}, env=observer_env))
    processes.append(ProcessSpec("world_sim", "world_sim", "world_node", "world_sim.world_node", "world_sim",
                                 parameters={**world, **overrides.get("world_sim", {})}, params_file=params,
                                 env=env, stop_group="world_sim"))
    processes.append(ProcessSpec("planner", "swarm_planner", "planner_node", "swarm_planner.planner_node", "planner",
                                 parameters={**planner, **overrides.get("planner", {})}, params_file=params,
                                 env=env, stop_group="planner"))
    batched = args.agents_per_process > 1 and args.agent_topics == "swarm"  # every agent process, even of one
    safety = agent_safety(args, scenario_file, overrides.get("world_sim", {}))
    agent = {"formation_config": str(formation), **safety, **overrides.get("agent", {})}
    grouped = {"formation_config": str(formation), **safety,
               **({"state_input": "swarm_states", "command_output": "swarm_commands"} if batched else {}),
               **overrides.get("agent", {})}
    for group in agent_groups([int(i) for i in scenario.uav_ids], args.agents_per_process):
        if len(group) == 1 and not batched:
            processes.append(ProcessSpec(
                f"agent{group[0]}", "uav_agent", "agent_node", "uav_agent.agent_node", "agent",
                namespace=f"/uav{group[0]}", parameters={**agent, "uav_id": group[0]}, params_file=params, env=env,
                stop_group="agent"))
        else:
            processes.append(ProcessSpec(
                f"agents{group[0]}-{group[-1]}", "uav_agent", "agent_node", "uav_agent.agent_node", None,
                parameters=dict(grouped), params_file=params, arguments=("--group", ",".join(map(str, group))),
                env=env, stop_group="agent"))
    monitor = ProcessSpec(
        "run_monitor", "swarm_bringup", "run_monitor", "swarm_bringup.run_monitor", MONITOR_NODE,
        parameters={"scenario": scenario_file, "formation_config": str(formation), "timeout": float(timeout),
                    "real_time_factor": float(rtf), "startup_timeout": float(args.startup_timeout),
                    "batched_status": batched, "summary": str((out / "summary.json").resolve()),
                    "context": run_context(args, rtf, scenario_path),
                    "status_period": 0.0 if args.quiet else float(args.status_period),
                    **overrides.get("swarm_monitor", {})},
        env=env)
    return RunDescription(scenario, scenario_path, out, tuple(processes), monitor, float(timeout), float(rtf),
                          args.stepping, formation, derive, batched, env)


def agent_safety(args: argparse.Namespace, scenario_file: str, world: dict[str, Any]) -> dict[str, Any]:
    """The agents' safety filter parameters: on/off, the world's scenario, vehicle limits and control period."""
    fixed_wing = (args.model or "fixed_wing") == "fixed_wing"
    if args.safety_filter == "on" and not fixed_wing:
        raise RunError(f"--safety-filter on: the filter models the fixed wing, not --model {args.model}")
    on = fixed_wing and args.safety_filter != "off"
    period = args.control_period if args.control_period is not None else lockstep_period(args.params)
    return {"safety_filter": on, "scenario": scenario_file, "control_period": float(period),
            **{name: world[name] for name in VEHICLE_PARAMETERS if name in world}}


def run_context(args: argparse.Namespace, rtf: float, scenario_path: Path) -> str:
    """The run's settings that summary.json records, as JSON text (a string parameter of the monitor)."""
    control_period = None
    if args.stepping == "lockstep":
        control_period = args.control_period if args.control_period is not None else lockstep_period(args.params)
    return json.dumps({
        "scenario": str(scenario_path), "agents_per_process": int(args.agents_per_process),
        "agent_topics": args.agent_topics, "requested_real_time_factor": "max" if rtf == 0 else f"{rtf:g}",
        "stepping": args.stepping, "control_period_s": control_period,
        "bag": str((Path(args.record) / "bag").resolve()) if args.record else None,
    })


def lockstep_period(params: Path) -> float:
    """The control period of the parameter file's world_sim, else world_sim's default."""
    from world_sim.world_parameters import PARAMETERS

    document = yaml.safe_load(Path(params).read_text()) or {}
    value = document.get("world_sim", {}).get("ros__parameters", {}).get("control_period")
    default = PARAMETERS["control_period"].default
    assert isinstance(default, float)
    return float(default if value is None else value)
