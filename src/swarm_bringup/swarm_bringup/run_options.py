"""The options of a run, defined once: ``swarm run``'s command line and ``swarm.launch.py``'s arguments.

Each :class:`RunOption` has a name, a default, a help text and a parser from text (argparse's
``type``; a launch argument's value goes through the same parser). :func:`add_run_arguments` builds
the argparse options, :func:`from_launch_arguments` turns the launch file's string arguments into
the same :class:`argparse.Namespace`, so ``ros2 launch ... --show-args`` lists exactly the options
of ``run`` and both end in :func:`swarm_bringup.run_description.describe_run`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_bringup import CONFIG_DIR
from swarm_bringup.cli_args import non_negative_int, positive_float, positive_int, speed_factor, tcp_port
from swarm_planner.mission import PLANNERS
from world_sim.world_parameters import MODELS, STEPPING

FOXGLOVE_PORT = 8765  # the Foxglove WebSocket protocol's customary port
NODE_KINDS = ("world_sim", "planner", "agent", "recorder", "foxglove_bridge", "swarm_monitor")  # --set targets


def _choice(*choices: str) -> Callable[[str], str]:
    def parse(text: str) -> str:
        if text not in choices:
            raise argparse.ArgumentTypeError(f"invalid choice {text!r} (choose from {', '.join(choices)})")
        return text

    parse.__name__ = "choice"
    return parse


def _boolean(text: str) -> bool:
    if text.lower() not in ("true", "false"):
        raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")
    return text.lower() == "true"


@dataclass(frozen=True)
class RunOption:
    """One option of ``run`` (``--name-with-dashes``) and of the launch file (``name:=``)."""

    name: str
    help: str
    parse: Callable[[str], Any] = str
    default: Any = None
    metavar: str | None = None
    flag: bool = False  # a switch on the command line, true|false in the launch file
    repeated: bool = False  # --set: given several times; in the launch file separated by ';'

    @property
    def flag_name(self) -> str:
        return "--" + self.name.replace("_", "-")


OPTIONS = (
    RunOption("record", "record every swarm topic to DIR/bag (rosbag2, MCAP) and write DIR/summary.json", Path,
              metavar="DIR"),
    RunOption("out", "where summary.json and logs go (default: the record DIR or results/run-<name>)", Path,
              metavar="DIR"),
    RunOption("stepping", "lockstep (default): fixed control period, the world waits for every agent, the outcome "
                          "does not depend on speed or load; free: wall-clock ticks", _choice(*STEPPING),
              "lockstep"),
    RunOption("rtf", "lockstep: cap at N x real time, or max (default: as fast as the slowest node); free: the "
                     "real-time factor (default 20)", speed_factor, metavar="N|max"),
    RunOption("control_period", "lockstep control period in simulated s (default: world_sim's control_period)",
              positive_float, metavar="S"),
    RunOption("agents_per_process", "run K agent nodes per process (one executor) for large swarms (default 1)",
              positive_int, 1, metavar="K"),
    RunOption("agent_topics", "topics of the agents with agents_per_process K > 1: swarm (/swarm/states in, one "
                              "message per process and instant on /swarm/commands and /swarm/formation_status) or "
                              "uav (/uavN/state, /uavN/cmd_accel, /uavN/formation_status); with K = 1 every agent "
                              "uses the per-UAV topics (default swarm)", _choice("swarm", "uav"), "swarm"),
    RunOption("algorithm", f"planner algorithm, one of {', '.join(PLANNERS)} (default: the planner's)",
              _choice(*PLANNERS)),
    RunOption("seed", "planner seed (default: the planner's)", non_negative_int),
    RunOption("model", f"vehicle model of world_sim, one of {', '.join(MODELS)} (default: world_sim's)",
              _choice(*MODELS)),
    RunOption("safety_filter", "on|off: every agent filters its commands through the safety filter "
                               "(uav_agent.safety_filter; default on; it models the fixed wing: off with --model "
                               "double_integrator)", _choice("on", "off"), metavar="on|off"),
    RunOption("allow_infeasible", "fly a plan with infeasible UAVs (the planner's diagnosis) and leave the rest to "
                                  "the safety filter; default: refuse it before the clock starts (exit code 3)",
              _boolean, False, flag=True),
    RunOption("params", "ROS parameter file of all nodes (default config/swarm_params.yaml)", Path,
              CONFIG_DIR / "swarm_params.yaml"),
    RunOption("formation", "formation/consensus configuration of the agents (default: config/formation.yaml when "
                           "it fits the scenario, else one derived from the scenario, written to OUT)", Path),
    RunOption("timeout", "simulated seconds before giving up (default: 2.5 x the slowest straight flight + 60)",
              positive_float),
    RunOption("startup_timeout", "wall seconds until the simulated clock must run (default 120; large swarms need "
                                 "more)", positive_float, 120.0),
    RunOption("set", f"extra ROS parameter NODE:NAME:=VALUE for one node kind ({', '.join(NODE_KINDS)}); "
                     "repeatable (launch: separate with ';')", str, metavar="NODE:NAME:=VALUE", repeated=True),
    RunOption("multi_host", "discover peers on the subnet instead of localhost only", _boolean, False, flag=True),
    RunOption("foxglove", f"serve a Foxglove live view on ws://127.0.0.1:PORT (default {FOXGLOVE_PORT}), localhost "
                          "only; layout config/foxglove_layout.json", tcp_port, metavar="PORT"),
    RunOption("quiet", "no status line while the run flies (warnings still print)", _boolean, False, flag=True),
    RunOption("status_period", "simulated s between plain status lines when the output is not a terminal "
                               "(default 30; on a terminal one live line instead)", positive_float, 30.0,
              metavar="S"),
    RunOption("discovery_server", "start a Fast DDS Discovery Server and make every node its client (large swarms; "
                                  "launch: give ADDRESS:PORT of a running one)", _boolean, False, flag=True),
)


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``run`` on an argparse parser (everything but the scenario); ``command_line`` (what the
    bag records as the run's command) starts empty: the caller sets it."""
    parser.set_defaults(command_line="")
    for option in OPTIONS:
        if option.flag:
            parser.add_argument(option.flag_name, dest=option.name, action="store_true", help=option.help)
        elif option.repeated:
            parser.add_argument(option.flag_name, dest=option.name, action="append", default=[],
                                metavar=option.metavar, help=option.help)
        elif option.name == "foxglove":
            parser.add_argument(option.flag_name, dest=option.name, nargs="?", const=FOXGLOVE_PORT, type=option.parse,
                                default=None, metavar=option.metavar, help=option.help)
        else:
            parser.add_argument(option.flag_name, dest=option.name, type=option.parse, default=option.default,
                                metavar=option.metavar, help=option.help)


def launch_default(option: RunOption) -> str:
    """The launch argument's default text ('' for none; flags 'false')."""
    if option.flag:
        return "false"
    return "" if option.default is None or option.repeated else str(option.default)


def from_launch_arguments(scenario: str, values: dict[str, str]) -> argparse.Namespace:
    """The launch file's string arguments as the Namespace ``run`` would parse (same parsers; '' = unset).

    Raises ``argparse.ArgumentTypeError`` naming the argument for a bad value.
    """
    parsed: dict[str, Any] = {"scenario": Path(scenario), "discovery_address": None, "command_line": ""}
    for option in OPTIONS:
        text = values.get(option.name, "").strip()
        try:
            if option.repeated:
                parsed[option.name] = [item.strip() for item in text.split(";") if item.strip()]
            elif option.name == "discovery_server":  # launch: the address of a server that runs already
                parsed[option.name] = False
                parsed["discovery_address"] = text if text not in ("", "false") else None
            elif option.flag:
                parsed[option.name] = option.parse(text or "false")
            else:
                parsed[option.name] = option.default if text == "" else option.parse(text)
        except (argparse.ArgumentTypeError, ValueError) as error:
            raise argparse.ArgumentTypeError(f"launch argument {option.name}:={text}: {error}") from None
    return argparse.Namespace(**parsed)
