"""``swarm.launch.py`` starts exactly the processes ``swarm run`` spawns (both from the one run description).

The launch file runs with recording stand-ins for ``launch``/``launch_ros`` (tests/launch_standins;
PyPI has neither); the launcher runs with ``subprocess.Popen`` and its in-process monitor replaced
by recorders. Each process of the launch (package, executable → console script module, node name,
namespace, arguments, parameter file, parameters, environment additions) must equal what the
launcher actually spawns, for scenarios 1, 2 and a generated 20-UAV scenario, with and without
grouped agents.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import sys
from pathlib import Path

import pytest
import yaml
from conftest import REPO

pytestmark = pytest.mark.ros  # the launcher's monitor module needs the built workspace
STANDINS = Path(__file__).resolve().parent / "launch_standins"
LAUNCH_FILE = REPO / "src" / "swarm_bringup" / "launch" / "swarm.launch.py"


class FakeProcess:
    """What the launcher gets instead of a child: alive until signalled, exit code 0."""

    def __init__(self, command: list[str], **kwargs) -> None:
        self.command, self.env, self.returncode = command, kwargs["env"], None

    def poll(self) -> int | None:
        return self.returncode

    def send_signal(self, _signal: int) -> None:
        self.returncode = 0

    def wait(self, timeout: float | None = None) -> int:
        self.returncode = 0
        return 0


def console_modules() -> dict[tuple[str, str], str]:
    """(package, executable) -> module, from every package's setup.py console_scripts."""
    result = {}
    for setup in (REPO / "src").glob("*/setup.py"):
        for node in ast.walk(ast.parse(setup.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and " = " in node.value \
                    and ":" in node.value:
                executable, target = (part.strip() for part in node.value.split("="))
                result[(setup.parent.name, executable)] = target.split(":")[0]
    return result


def normalized_argv(command: list[str]) -> dict:
    """A spawned ``python -m MODULE ARGS --ros-args ...`` as its parts (``-p`` values parsed as rcl does: YAML)."""
    assert command[1] == "-m"
    split = command.index("--ros-args")
    result: dict = {"module": command[2], "arguments": command[3:split], "node": None, "namespace": None,
                    "params_file": None, "parameters": {}}
    rest = command[split + 1:]
    for flag, value in zip(rest[::2], rest[1::2], strict=True):
        if flag == "-r" and value.startswith("__node:="):
            result["node"] = value.removeprefix("__node:=")
        elif flag == "-r" and value.startswith("__ns:="):
            result["namespace"] = value.removeprefix("__ns:=")
        elif flag == "--params-file":
            result["params_file"] = value
        elif flag == "-p":
            name, _, text = value.partition(":=")
            result["parameters"][name] = yaml.safe_load(text)
        else:
            raise AssertionError(f"unexpected ROS argument {flag} {value}")
    return result


def normalized_node(node, modules: dict) -> dict:
    """A launch_ros Node stand-in as the same parts."""
    files = [entry for entry in node.parameters if isinstance(entry, str)]
    values = {}
    for entry in node.parameters:
        if isinstance(entry, dict):
            values.update({name: getattr(value, "value", value) for name, value in entry.items()})
    assert node.remappings == []
    return {"module": modules[(node.package, node.executable)], "arguments": node.arguments, "node": node.name,
            "namespace": node.namespace, "params_file": files[0] if files else None, "parameters": values}


def launch_module(monkeypatch):
    """swarm.launch.py imported with the stand-ins of launch/launch_ros in their place."""
    monkeypatch.syspath_prepend(str(STANDINS))
    for name in [m for m in sys.modules if m.split(".")[0] in ("launch", "launch_ros")]:
        monkeypatch.delitem(sys.modules, name)
    spec = importlib.util.spec_from_file_location("swarm_launch_under_test", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def launched(monkeypatch, scenario: Path, arguments: dict[str, str]) -> tuple[list, object]:
    """Run the launch file's description with the stand-ins: (its Node stand-ins, its event handler)."""
    module = launch_module(monkeypatch)
    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler
    from launch_ros.actions import Node

    description = module.generate_launch_description()
    declared = {e.name: e.default_value for e in description.entities if isinstance(e, DeclareLaunchArgument)}
    unknown = set(arguments) - set(declared) - {"scenario"}
    assert not unknown, unknown
    context = LaunchContext({**declared, **arguments, "scenario": str(scenario)})
    (opaque,) = [e for e in description.entities if isinstance(e, OpaqueFunction)]
    actions = opaque.function(context)
    nodes = [a for a in actions if isinstance(a, Node)]
    (handler,) = [a.event_handler for a in actions if isinstance(a, RegisterEventHandler)]
    return nodes, handler


def spawned(monkeypatch, scenario: Path, options: list[str]) -> tuple[list[FakeProcess], dict]:
    """Run the launcher with recorders: (its spawned processes, its in-process monitor's parameters)."""
    from swarm_bringup import launcher, run_monitor

    processes: list[FakeProcess] = []
    monitor: dict = {}

    def popen(command, **kwargs):
        processes.append(FakeProcess(command, **kwargs))
        return processes[-1]

    def monitor_run(parameters, _processes, interrupted):
        monitor.update(parameters)
        return run_monitor.RunOutcome({"all_goals_reached": True, "collided": {}}, "test")

    for name in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT"):
        monkeypatch.delenv(name, raising=False)  # restored after the test: the launcher sets them in its process
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setattr(launcher.subprocess, "Popen", popen)
    monkeypatch.setattr(run_monitor, "monitor_run", monitor_run)
    assert launcher.main(["run", str(scenario), *options]) == 0
    return processes, monitor


def generated_scenario(folder: Path, n: int) -> Path:
    from swarm_analysis.scenario_generator import generate_scenario, scenario_yaml

    path = folder / f"swarm{n}.yaml"
    path.write_text(scenario_yaml(generate_scenario(n, 3, 20.0).scenario, f"test: {n} UAVs"))
    return path


CASES = [  # (scenario, run options, the same as launch arguments)
    ("scenario1", ["--algorithm", "pso", "--seed", "4"], {"algorithm": "pso", "seed": "4"}),
    ("scenario2", ["--rtf", "5", "--control-period", "0.2", "--record", "{tmp}/rec", "--set",
                   "agent:loss_probability:=0.2", "--set", "world_sim:initial_speed:=45.0"],
     {"rtf": "5", "control_period": "0.2", "record": "{tmp}/rec",
      "set": "agent:loss_probability:=0.2; world_sim:initial_speed:=45.0"}),
    ("scenario2", ["--agents-per-process", "4", "--stepping", "free", "--multi-host"],
     {"agents_per_process": "4", "stepping": "free", "multi_host": "true"}),
    ("generated20", ["--timeout", "50"], {"timeout": "50"}),
    ("generated20", ["--agents-per-process", "6", "--agent-topics", "uav", "--model", "double_integrator"],
     {"agents_per_process": "6", "agent_topics": "uav", "model": "double_integrator"}),
    ("generated20", ["--agents-per-process", "7"], {"agents_per_process": "7"}),
]


@pytest.mark.parametrize(("scenario_name", "options", "arguments"), CASES)
def test_the_launch_file_starts_what_the_launcher_spawns(monkeypatch, tmp_path, scenario_name, options, arguments):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ROS_DISCOVERY_SERVER", raising=False)
    scenario = (generated_scenario(tmp_path, 20) if scenario_name == "generated20"
                else REPO / "config" / f"{scenario_name}.yaml")
    options = [item.replace("{tmp}", str(tmp_path / "run")) for item in options]
    launch_arguments = {k: v.replace("{tmp}", str(tmp_path / "launch")) for k, v in arguments.items()}
    before = dict(os.environ)
    processes, monitor_parameters = spawned(monkeypatch, scenario, [*options, "--out", str(tmp_path / "run")])
    nodes, handler = launched(monkeypatch, scenario, {**launch_arguments, "out": str(tmp_path / "launch")})
    modules = console_modules()

    monitor_node = handler.target_action
    assert monitor_node.executable == "run_monitor" and type(handler.on_exit[0]).__name__ == "Shutdown"
    assert nodes[-1] is monitor_node
    agents = nodes[:-1]
    assert len(agents) == len(processes)
    for process, node in zip(processes, agents, strict=True):
        expected = normalized_argv(process.command)
        got = normalized_node(node, modules)
        for part in ("module", "arguments", "node", "namespace", "params_file"):
            assert got[part] == expected[part], (part, got, expected)
        assert _relocated(got["parameters"], tmp_path) == _relocated(expected["parameters"], tmp_path)
        added = {k: v for k, v in process.env.items() if before.get(k) != v and k != "ROS_DOMAIN_ID"}
        assert node.additional_env.items() >= added.items()
        assert node.additional_env == {k: process.env[k] for k in node.additional_env}
    launched_monitor = normalized_node(monitor_node, modules)
    assert launched_monitor["module"] == "swarm_bringup.run_monitor" and launched_monitor["node"] == "swarm_monitor"
    in_process = {k: v for k, v in monitor_parameters.items() if k != "status_live"}  # run's own: a live line
    assert _relocated(launched_monitor["parameters"], tmp_path) == _relocated(in_process, tmp_path)
    grouped = [p for p in processes if "--group" in p.command]
    assert all(normalized_argv(p.command)["node"] is None for p in grouped)  # no __node remap of a group
    ids = sorted(int(i) for p in processes for i in _uav_ids(p.command))
    n = 20 if scenario_name == "generated20" else 9
    assert ids == list(range(n))  # every UAV has exactly one agent


def _uav_ids(command: list[str]) -> list[str]:
    if "--group" in command:
        return command[command.index("--group") + 1].split(",")
    parameters = normalized_argv(command)["parameters"]
    return [str(parameters["uav_id"])] if "uav_id" in parameters else []


def _relocated(parameters: dict, tmp_path: Path) -> dict:
    """The run's own folder (launch vs run output) named alike, and the recorded command line (``swarm run ...``
    against ``ros2 launch ...``) left out, so that only the rest is compared."""
    if "run_record" in parameters:  # compared as a mapping, without the command line
        record = json.loads(parameters["run_record"])
        parameters = {**parameters, "run_record": {**record, "command": "COMMAND"}}
    text = yaml.safe_dump(parameters, width=1 << 20)  # no folded lines: a path is replaced whole
    for folder in ("run", "launch"):
        text = text.replace(str((tmp_path / folder).resolve()), "OUT")
    return yaml.safe_load(text)


def test_show_args_lists_every_option_of_run(monkeypatch):
    from swarm_bringup.run_options import OPTIONS

    module = launch_module(monkeypatch)
    from launch.actions import DeclareLaunchArgument

    declared = [e for e in module.generate_launch_description().entities if isinstance(e, DeclareLaunchArgument)]
    assert [e.name for e in declared] == ["scenario", *(o.name for o in OPTIONS)]
    assert all(e.description for e in declared)
