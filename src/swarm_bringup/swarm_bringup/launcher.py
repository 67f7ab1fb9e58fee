"""Start, watch and stop the whole swarm: ``./scripts/swarm run`` (console: ``ros2 run swarm_bringup swarm_run run``).

``run SCENARIO`` starts world_sim, the planner, the agents (one process each, or K per process
with --agents-per-process) and optionally the bag recorder, each as its own OS process on the
caller's ROS_DOMAIN_ID, with localhost-only discovery unless --multi-host. A monitor node in
this process follows the UAV states until every UAV has arrived (or collided) or a timeout,
then stops everything (SIGINT, then SIGTERM/SIGKILL after a grace period; children also die with
the launcher through PR_SET_PDEATHSIG) and writes OUT/summary.json. Exit code 0 only when every
UAV reached its goal without collision; 1 on mission failure or a crashed process; 2 on bad input.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from swarm_bringup import CONFIG_DIR
from swarm_bringup.cli_args import non_negative_int, positive_float, positive_int, speed_factor, tcp_port
from swarm_bringup.discovery import DiscoveryServer, discovery_environment, super_client
from swarm_bringup.run_metrics import formation_graph
from swarm_planner.mission import PLANNERS
from uav_agent.consensus_cli import ConfigError, load_config
from uav_agent.delay_margin import delay_margin, leader_follower_margin
from uav_agent.derived_formation import derived_formation
from world_sim.scenario import Scenario, ScenarioError, load_scenario

DEFAULT_FORMATION = CONFIG_DIR / "formation.yaml"
FOXGLOVE_PORT = 8765  # the Foxglove WebSocket protocol's customary port
GRACE_PERIOD = 5.0  # s a process gets to exit after SIGINT before SIGTERM, then SIGKILL
PR_SET_PDEATHSIG = 1
NODE_KINDS = ("world_sim", "planner", "agent", "recorder", "foxglove_bridge")  # the names --set accepts


def die_with_parent() -> None:
    """preexec_fn: the child gets SIGTERM if the launcher dies, so no process is orphaned."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


@dataclass
class Child:
    name: str
    command: list[str]
    process: subprocess.Popen
    log_path: Path


class SwarmProcesses:
    """The OS processes of one run, started and stopped together."""

    def __init__(self, log_dir: Path, env: dict[str, str]) -> None:
        self.log_dir, self.env = log_dir, env
        self.children: list[Child] = []
        log_dir.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, module: str, ros_args: list[str], extra: list[str] = (),
              env: dict[str, str] | None = None) -> Child:
        command = [sys.executable, "-m", module, *extra, "--ros-args", *ros_args]
        log_path = self.log_dir / f"{name}.log"
        log = log_path.open("w")
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                   env=self.env if env is None else env, preexec_fn=die_with_parent)
        log.close()
        child = Child(name, command, process, log_path)
        self.children.append(child)
        return child

    def crashed(self) -> list[Child]:
        return [c for c in self.children if c.process.poll() is not None]

    def stop(self, names_in_order: list[list[str]]) -> dict[str, int]:
        """Stop groups of processes in order (SIGINT, grace period, SIGTERM, SIGKILL); exit codes."""
        codes: dict[str, int] = {}
        for group in names_in_order:
            members = [c for c in self.children if any(c.name.startswith(n) for n in group)]
            for child in members:
                if child.process.poll() is None:
                    child.process.send_signal(signal.SIGINT)
            deadline = time.monotonic() + GRACE_PERIOD
            for child in members:
                for sig in (None, signal.SIGTERM, signal.SIGKILL):
                    if sig is not None and child.process.poll() is None:
                        print(f"swarm run: {child.name} still running {GRACE_PERIOD:g} s after "
                              f"{'SIGINT' if sig == signal.SIGTERM else 'SIGTERM'}; sending {sig.name} "
                              f"(log {child.log_path})", file=sys.stderr)
                        child.process.send_signal(sig)
                        deadline = time.monotonic() + GRACE_PERIOD
                    try:
                        child.process.wait(timeout=max(deadline - time.monotonic(), 0.1))
                        break
                    except subprocess.TimeoutExpired:
                        continue
                codes[child.name] = child.process.returncode
        return codes


def log_tail(path: Path, lines: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--record", metavar="DIR", type=Path,
                        help="record every swarm topic to DIR/bag (rosbag2, MCAP) and write DIR/summary.json")
    parser.add_argument("--out", metavar="DIR", type=Path,
                        help="where summary.json and logs go (default: the --record DIR or results/run-<name>)")
    parser.add_argument("--stepping", choices=("lockstep", "free"), default="lockstep",
                        help="lockstep (default): fixed control period, the world waits for every agent, the "
                             "outcome does not depend on speed or load; free: wall-clock ticks")
    parser.add_argument("--rtf", type=speed_factor, default=None, metavar="N|max",
                        help="lockstep: cap at N x real time, or max (default: as fast as the slowest node); "
                             "free: the real-time factor (default 20)")
    parser.add_argument("--control-period", type=positive_float, default=None, metavar="S",
                        help="lockstep control period in simulated s (default: swarm_params.yaml, 0.1)")
    parser.add_argument("--agents-per-process", type=positive_int, default=1, metavar="K",
                        help="run K agent nodes per process (one executor) for large swarms (default 1)")
    parser.add_argument("--agent-topics", choices=("swarm", "uav"), default="swarm",
                        help="topics of the agents with --agents-per-process K > 1: swarm (states from "
                             "/swarm/states; one message per process and instant on /swarm/commands and, at status "
                             "instants, /swarm/formation_status) or uav (/uavN/state, /uavN/cmd_accel, "
                             "/uavN/formation_status); with K = 1 every agent uses the per-UAV topics (default swarm)")
    parser.add_argument("--algorithm", choices=PLANNERS, default=None,
                        help="planner algorithm (default: config/swarm_params.yaml)")
    parser.add_argument("--seed", type=non_negative_int, default=None, help="planner seed")
    parser.add_argument("--model", choices=("fixed_wing", "double_integrator"), default=None,
                        help="vehicle model of world_sim (default: config/swarm_params.yaml)")
    parser.add_argument("--params", type=Path, default=CONFIG_DIR / "swarm_params.yaml",
                        help="ROS parameter file of all nodes (default config/swarm_params.yaml)")
    parser.add_argument("--formation", type=Path, default=None,
                        help="formation/consensus configuration of the agents (default: config/formation.yaml when "
                             "it fits the scenario, else one derived from the scenario, written to OUT)")
    parser.add_argument("--timeout", type=positive_float, default=None,
                        help="simulated seconds before giving up (default: 2.5 x the slowest straight flight)")
    parser.add_argument("--startup-timeout", type=positive_float, default=120.0,
                        help="wall seconds until the simulated clock must run (default 120; large swarms need more)")
    parser.add_argument("--set", action="append", default=[], metavar="NODE:NAME:=VALUE",
                        help=f"extra ROS parameter for one node kind ({', '.join(NODE_KINDS)})")
    parser.add_argument("--multi-host", action="store_true",
                        help="discover peers on the subnet instead of localhost only")
    parser.add_argument("--foxglove", nargs="?", const=FOXGLOVE_PORT, type=tcp_port, default=None, metavar="PORT",
                        help=f"serve a Foxglove live view on ws://127.0.0.1:PORT (default {FOXGLOVE_PORT}), "
                             "localhost only; open the printed link, layout config/foxglove_layout.json")
    parser.add_argument("--discovery-server", action="store_true",
                        help="start a Fast DDS Discovery Server and make every node its client (large swarms); "
                             "the recorder runs as a super client")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarm", description="Run the UAV swarm end to end.")
    sub = parser.add_subparsers(dest="command", required=True)  # demo and report: swarm_analysis
    run = sub.add_parser("run", help="run a scenario through all nodes")
    run.add_argument("scenario", type=Path, help="scenario YAML, e.g. config/scenario2.yaml")
    add_run_arguments(run)
    return parser


def node_overrides(settings: list[str]) -> dict[str, list[str]]:
    """Parse --set NODE:NAME:=VALUE into per-node ``-p NAME:=VALUE`` arguments."""
    result: dict[str, list[str]] = {}
    for item in settings:
        node, _, assignment = item.partition(":")
        if node not in NODE_KINDS or ":=" not in assignment:
            raise ValueError(f"--set {item!r}: expected NODE:NAME:=VALUE with NODE one of {', '.join(NODE_KINDS)}")
        result.setdefault(node, []).extend(["-p", assignment])
    return result


def formation_mismatch(scenario: Scenario, scenario_path: Path, formation_path: Path) -> str | None:
    """Why a formation file cannot fly a scenario (its graph must have one node per UAV id), or None."""
    try:
        config = load_config(formation_path)
    except ConfigError as error:
        return str(error)
    nodes = set(range(config.graph.n))
    ids = {int(i) for i in scenario.uav_ids}
    if config.graph.n != scenario.n_uavs or ids != nodes:
        return (f"--formation {formation_path} has a graph of {config.graph.n} UAVs (ids 0..{config.graph.n - 1}) "
                f"but {scenario_path} has {scenario.n_uavs} UAVs (ids {sorted(ids)}); "
                f"not in the graph: {sorted(ids - nodes)}, without a UAV: {sorted(nodes - ids)}")
    return None


def write_derived_formation(scenario: Scenario, path: Path) -> str | None:
    """Write the formation derived from the scenario (uav_agent.derived_formation) with the gains of
    config/formation.yaml; print its delay margins. Returns why it cannot fly (delay >= the flown
    controller's margin), or None."""
    base = yaml.safe_load(DEFAULT_FORMATION.read_text())
    document = derived_formation(base, scenario.uav_ids, scenario.starts, scenario.goals)
    path.write_text(f"# Derived by swarm run from {scenario.name}: a chain in the lateral order of the starts, "
                    f"the settings of {DEFAULT_FORMATION}\n" + yaml.safe_dump(document, sort_keys=False))
    config = load_config(path)
    margin = delay_margin(config.graph.laplacian, config.gains, config.h)
    flown = leader_follower_margin(config.graph.laplacian, config.formation_gains, config.leader)
    print(f"swarm run: formation derived for {scenario.n_uavs} UAVs ({path}): chain "
          f"{'-'.join(str(a) for a, _ in document['graph']['edges'])}-{document['graph']['edges'][-1][1]}, "
          f"delay margin of the flown controller tau*_LF = {flown.tau:.3f} s (Eq. 16 loop: tau* = "
          f"{margin.tau:.3f} s), configured tau = {config.tau:g} s")
    if not config.tau < flown.tau:
        return (f"the configured delay tau = {config.tau:g} s ({DEFAULT_FORMATION}) is not below the delay margin "
                f"tau*_LF = {flown.tau:.3f} s of the formation controller derived for {scenario.name}")
    return None


def default_timeout(scenario: Scenario) -> float:
    distance = np.linalg.norm(scenario.goals - scenario.starts, axis=1).max()
    return 2.5 * float(distance) / scenario.cruise_speed + 60.0


def run(args: argparse.Namespace) -> int:
    """Run one scenario; returns the process exit code."""
    from swarm_bringup.run_monitor import monitor_run

    scenario = load_scenario(args.scenario)
    for path, what in ((args.params, "--params"), (args.formation, "--formation")):
        if path is not None and not path.is_file():
            print(f"swarm run: {what} {path}: no such file", file=sys.stderr)
            return 2
    try:
        overrides = node_overrides(args.set)
    except ValueError as error:
        print(f"swarm run: {error}", file=sys.stderr)
        return 2
    if args.record and (args.record / "bag").exists():
        print(f"swarm run: --record {args.record}: {args.record / 'bag'} exists already; choose a new folder "
              "(a bag is never overwritten)", file=sys.stderr)
        return 2
    if args.rtf is None:
        args.rtf = 0.0 if args.stepping == "lockstep" else 20.0
    if args.stepping == "free" and args.rtf == 0:
        print("swarm run: --rtf max needs --stepping lockstep (free stepping runs at a set real-time factor)",
              file=sys.stderr)
        return 2
    out = args.out or args.record or Path("results") / f"run-{scenario.name}"
    derive = args.formation is None and formation_mismatch(scenario, args.scenario, DEFAULT_FORMATION) is not None
    if args.formation is None:
        args.formation = DEFAULT_FORMATION
    mismatch = None if derive else formation_mismatch(scenario, args.scenario, args.formation)
    if mismatch:
        print(f"swarm run: {mismatch}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    if derive:
        args.formation = out / "formation.yaml"
        refusal = write_derived_formation(scenario, args.formation)
        if refusal:
            print(f"swarm run: {refusal}", file=sys.stderr)
            return 2
    elif args.formation.resolve() != (out / "formation.yaml").resolve():
        shutil.copyfile(args.formation, out / "formation.yaml")  # the run's record: which formation flew
    graph = formation_graph(load_config(args.formation))
    speed = "max" if args.rtf == 0 else f"{args.rtf:g}"
    env = discovery_environment(args.multi_host)
    processes = SwarmProcesses(out / "logs", env)
    server = None
    if args.discovery_server:
        try:
            server = DiscoveryServer(out / "logs" / "discovery_server.log", env, die_with_parent)
        except (FileNotFoundError, RuntimeError) as error:
            print(f"swarm run: --discovery-server: {error}", file=sys.stderr)
            return 1
        env = processes.env = server.client_environment(env)
        os.environ["ROS_DISCOVERY_SERVER"] = server.address  # the monitor in this process, too
    via_server = "ROS_DISCOVERY_SERVER" in env  # ours, or one given in the caller's environment
    discovery = (f"discovery server {env['ROS_DISCOVERY_SERVER']}" if via_server else
                 f"{env['ROS_AUTOMATIC_DISCOVERY_RANGE'].lower()} discovery")
    print(f"swarm run: scenario {scenario.name} ({scenario.n_uavs} UAVs) on ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} "
          f"({discovery}), {args.stepping} stepping, real-time factor {speed}")
    if args.foxglove is not None and not port_free(args.foxglove):
        print(f"swarm run: --foxglove {args.foxglove}: the port is in use; choose another", file=sys.stderr)
        return 2
    print(f"swarm run: {watch_hint(env, args.foxglove)}")
    common = ["--params-file", str(args.params), "-p", f"scenario:={args.scenario.resolve()}"]
    stepping = ["-p", f"stepping:={args.stepping}"]
    timeout = args.timeout or default_timeout(scenario)
    world = [*common, *stepping, "-p", f"real_time_factor:={args.rtf}", "-p", f"end_time:={timeout}"]
    # the clock starts once the monitor (and the recorder) take every state: summary and bag hold the whole run
    world += ["-p", f"start_after_subscribers:=[swarm_monitor{',recorder' if args.record else ''}]"]
    if args.control_period is not None:
        world += ["-p", f"control_period:={args.control_period}"]
    if args.model:
        world += ["-p", f"dynamics_model:={args.model}"]
    world += overrides.get("world_sim", [])
    planner = [*common, *stepping, *overrides.get("planner", [])]
    if args.algorithm:
        planner += ["-p", f"algorithm:={args.algorithm}"]
    if args.seed is not None:
        planner += ["-p", f"seed:={args.seed}"]
    agent_files = ["--params-file", str(args.params), "-p", f"formation_config:={args.formation.resolve()}"]
    agent = [*agent_files, *overrides.get("agent", [])]
    grouped = [*agent_files, *(["-p", "state_input:=swarm_states", "-p", "command_output:=swarm_commands"]
                               if args.agent_topics == "swarm" else []), *overrides.get("agent", [])]
    interrupted = {"signal": None}

    def on_signal(signum: int, _frame: object) -> None:
        interrupted["signal"] = signum

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    began = time.monotonic()
    try:
        if args.record:
            processes.start("recorder", "swarm_bringup.recorder_node",
                            ["--params-file", str(args.params), "-p", f"output:={(args.record / 'bag').resolve()}",
                             *overrides.get("recorder", [])], env=super_client(env))
        if args.foxglove is not None:  # before the world, so that a viewer sees the run from its first instant
            processes.start("foxglove_bridge", "swarm_bringup.foxglove_bridge",
                            ["-p", f"port:={args.foxglove}", *overrides.get("foxglove_bridge", [])],
                            env=super_client(env))
        processes.start("world_sim", "world_sim.world_node", world)
        processes.start("planner", "swarm_planner.planner_node", planner)
        ids = [int(i) for i in scenario.uav_ids]
        batched = args.agents_per_process > 1 and args.agent_topics == "swarm"  # every agent process, even of one
        for first in range(0, len(ids), args.agents_per_process):
            group = ids[first:first + args.agents_per_process]
            if len(group) == 1 and not batched:
                processes.start(f"agent{group[0]}", "uav_agent.agent_node",
                                [*agent, "-r", f"__ns:=/uav{group[0]}", "-p", f"uav_id:={group[0]}"])
            else:
                processes.start(f"agents{group[0]}-{group[-1]}", "uav_agent.agent_node",
                                grouped, extra=["--group", ",".join(map(str, group))])
        outcome = monitor_run(scenario, processes, timeout=timeout,
                              real_time_factor=args.rtf, interrupted=interrupted,
                              startup_timeout=args.startup_timeout, graph=graph, batched_status=batched)
    finally:
        codes = processes.stop([["agent"], ["planner"], ["world_sim"], ["recorder", "foxglove_bridge"]])
        if server is not None:
            codes["discovery_server"] = server.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    wall = time.monotonic() - began
    summary = outcome.summary
    summary.update({"scenario": str(args.scenario), "ros_domain_id": env["ROS_DOMAIN_ID"],
                    "agents_per_process": args.agents_per_process, "agent_topics": args.agent_topics,
                    "requested_real_time_factor": speed,
                    "stepping": args.stepping, "control_period_s": control_period(args) if args.stepping == "lockstep"
                    else None,
                    "discovery": "server" if via_server else env["ROS_AUTOMATIC_DISCOVERY_RANGE"].lower(),
                    "stop_reason": outcome.reason, "process_exit_codes": codes,
                    "launcher_wall_time_s": wall,
                    "bag": str((args.record / "bag").resolve()) if args.record else None})
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print_summary(summary)
    print(f"swarm run: summary written to {out / 'summary.json'}")
    for child in outcome.crashed:
        print(f"swarm run: process {child.name} exited early (code {child.process.returncode}); "
              f"log {child.log_path}:\n{log_tail(child.log_path)}", file=sys.stderr)
    if interrupted["signal"] is not None:
        return 130
    ok = summary.get("all_goals_reached") and not any(summary.get("collided", {}).values()) and not outcome.crashed
    return 0 if ok else 1


def watch_hint(env: dict[str, str], foxglove_port: int | None = None) -> str:
    """How to watch this run with what the machine has: the Foxglove link, the ros2 CLI where it exists."""
    hints = []
    if foxglove_port is not None:
        hints.append(f"watch live in Foxglove: open https://app.foxglove.dev/?ds=foxglove-websocket&ds.url="
                     f"ws://127.0.0.1:{foxglove_port} (layout: config/foxglove_layout.json)")
    prefix = f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}"
    if "ROS_DISCOVERY_SERVER" in env:
        prefix += f" ROS_DISCOVERY_SERVER={env['ROS_DISCOVERY_SERVER']} ROS_SUPER_CLIENT=TRUE"
    if shutil.which("ros2"):
        hints.append(f"watch with e.g. `{prefix} ros2 topic echo /uav0/state`")
    elif foxglove_port is None:
        hints.append("no ros2 CLI on this install: watch live with --foxglove, or replay a --record bag with "
                     "`./scripts/swarm play DIR/bag`")
    return "; ".join(hints)


def port_free(port: int) -> bool:
    """Whether nobody listens on 127.0.0.1:``port`` (TCP) right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def control_period(args: argparse.Namespace) -> float:
    """The lockstep control period of a run: --control-period, else the parameter file's world_sim value."""
    if args.control_period is not None:
        return args.control_period
    params = yaml.safe_load(args.params.read_text()) or {}
    return float(params.get("world_sim", {}).get("ros__parameters", {}).get("control_period", 0.1))


def print_summary(summary: dict) -> None:
    def fmt(value: object, unit: str = "", scale: float = 1.0) -> str:
        return "n/a" if value is None else f"{value * scale:.1f}{unit}" if isinstance(value, float) else str(value)

    reached = summary.get("goals_reached", {})
    print("\nrun summary")
    print(f"  stop reason            {summary.get('stop_reason')}")
    print(f"  goals reached          {sum(reached.values())}/{len(reached)}")
    print("  arrival times (s)      " + " ".join(
        f"{k}:{fmt(v)}" for k, v in summary.get("arrival_time_s", {}).items()))
    print(f"  flown length           {fmt(summary.get('total_flown_length_km'), ' km')}")
    print(f"  min UAV separation     {fmt(summary.get('min_uav_separation_m'), ' m')}")
    print(f"  min terrain clearance  {fmt(summary.get('min_terrain_clearance_m'), ' m')}")
    print(f"  min obstacle clearance {fmt(summary.get('min_obstacle_clearance_m'), ' m')}")
    print(f"  formation RMS error    {fmt(summary.get('formation_rms_error_m'), ' m')} to the planned slots; "
          f"relative: {fmt(summary.get('neighbour_relative_rms_m'), ' m')} between neighbours, "
          f"{fmt(summary.get('leader_relative_rms_m'), ' m')} to the leader")
    print(f"  replans                {summary.get('replans')}")
    print(f"  sim / wall time        {fmt(summary.get('sim_time_s'), ' s')} / {fmt(summary.get('wall_time_s'), ' s')}"
          f"  (real-time factor {fmt(summary.get('real_time_factor'))} of {summary.get('requested_real_time_factor')})")
    period = summary.get("control_period_s")
    print(f"  stepping               {summary.get('stepping')}" + (f", control period {period:g} s" if period else ""))


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return run(args)
    except ScenarioError as error:
        print(f"swarm: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
