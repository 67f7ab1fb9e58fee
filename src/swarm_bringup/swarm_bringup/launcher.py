"""Start, watch and stop the whole swarm: ``./scripts/swarm run`` (console: ``ros2 run swarm_bringup swarm_run run``).

``run SCENARIO`` starts world_sim, the planner, the agents (one process each, or K per process
with --agents-per-process) and optionally the bag recorder, each as its own OS process on the
caller's ROS_DOMAIN_ID, with localhost-only discovery unless --multi-host. A monitor node in
this process follows the UAV states until every UAV has arrived (or collided) or a timeout,
then stops everything (SIGINT, then SIGTERM/SIGKILL after a grace period; children also die with
the launcher through PR_SET_PDEATHSIG) and writes OUT/summary.json. Exit code 0 only when every
UAV reached its goal without collision; 1 on mission failure or a crashed process; 2 on bad input;
3 when the world refused the plan (infeasible UAVs without --allow-infeasible: nothing flew); 130
on SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from swarm_bringup.discovery import DiscoveryServer
from swarm_bringup.run_description import ProcessSpec, RunDescription, RunError, run_out_dir
from swarm_bringup.run_options import add_run_arguments
from swarm_bringup.run_setup import plan_run
from swarm_bringup.run_summary import REFUSED, mission_succeeded, write_summary
from swarm_node.parameters import ParameterError
from uav_agent.formation_config import ConfigError
from world_sim.scenario import Scenario, ScenarioError, load_scenario

if TYPE_CHECKING:
    from swarm_bringup.run_monitor import RunOutcome

EXIT_REFUSED = 3  # the plan was refused before the clock started
GRACE_PERIOD = 5.0  # s a process gets to exit after SIGINT before SIGTERM, then SIGKILL
PR_SET_PDEATHSIG = 1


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

    def start(self, spec: ProcessSpec) -> Child:
        """Spawn one process of the run description (``python -m``, log in LOG_DIR/NAME.log)."""
        command = spec.command(sys.executable)
        log_path = self.log_dir / f"{spec.name}.log"
        with log_path.open("w") as log:
            process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                       env={**self.env, **spec.env}, preexec_fn=die_with_parent)
        child = Child(spec.name, command, process, log_path)
        self.children.append(child)
        return child

    def crashed(self) -> list[Child]:
        return [c for c in self.children if c.process.poll() is not None]

    def stop(self, names_in_order: list[list[str]]) -> dict[str, int]:
        """Stop groups of processes in order (SIGINT, grace period, SIGTERM, SIGKILL); exit codes."""
        codes: dict[str, int] = {}
        for group in names_in_order:
            members = [c for c in self.children if c.name in group]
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarm", description="Run the UAV swarm end to end.")
    sub = parser.add_subparsers(dest="command", required=True)  # demo and report: swarm_analysis
    run = sub.add_parser("run", help="run a scenario through all nodes")
    run.add_argument("scenario", type=Path, help="scenario YAML, e.g. config/scenario2.yaml")
    add_run_arguments(run)
    return parser


def input_error(args: argparse.Namespace) -> str | None:
    """Why the files named by the options cannot start a run (checked before anything starts), or None."""
    for path, what in ((args.params, "--params"), (args.formation, "--formation")):
        if path is not None and not Path(path).is_file():
            return f"{what} {path}: no such file"
    if args.record and (Path(args.record) / "bag").exists():
        return (f"--record {args.record}: {Path(args.record) / 'bag'} exists already; choose a new folder "
                "(a bag is never overwritten)")
    if args.foxglove is not None and not port_free(args.foxglove):
        return f"--foxglove {args.foxglove}: the port is in use; choose another"
    return None


def describe(scenario: Scenario, args: argparse.Namespace) -> tuple[RunDescription, DiscoveryServer | None]:
    """The run's description, after starting its Discovery Server first when --discovery-server asks for one
    (every process of the description is then its client). RunError & co. for bad inputs."""
    if not args.discovery_server:
        return plan_run(scenario, args), None
    logs = run_out_dir(scenario, args) / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    server = DiscoveryServer(logs / "discovery_server.log", {**os.environ, "ROS_DOMAIN_ID": domain_id()},
                             die_with_parent)
    try:
        return plan_run(scenario, args, discovery_server=server.address), server
    except BaseException:
        server.stop()
        raise


def announce(description: RunDescription, env: dict[str, str], foxglove: int | None) -> str:
    """Print what runs where and how to watch it; returns the discovery kind for summary.json."""
    via_server = "ROS_DISCOVERY_SERVER" in env  # ours, or one given in the caller's environment
    discovery = (f"discovery server {env['ROS_DISCOVERY_SERVER']}" if via_server else
                 f"{env['ROS_AUTOMATIC_DISCOVERY_RANGE'].lower()} discovery")
    speed = "max" if description.real_time_factor == 0 else f"{description.real_time_factor:g}"
    scenario = description.scenario
    print(f"swarm run: scenario {scenario.name} ({scenario.n_uavs} UAVs) on ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} "
          f"({discovery}), {description.stepping} stepping, real-time factor {speed}")
    print(f"swarm run: {watch_hint(env, foxglove)}")
    return "server" if via_server else env["ROS_AUTOMATIC_DISCOVERY_RANGE"].lower()


def run(args: argparse.Namespace) -> int:
    """Run one scenario; returns the process exit code."""
    error = input_error(args)
    if error:
        print(f"swarm run: {error}", file=sys.stderr)
        return 2
    try:
        description, server = describe(load_scenario(args.scenario), args)
    except (RunError, ParameterError, ConfigError) as refusal:
        print(f"swarm run: {refusal}", file=sys.stderr)
        return 2
    except (FileNotFoundError, RuntimeError) as failure:
        print(f"swarm run: --discovery-server: {failure}", file=sys.stderr)
        return 1
    os.environ.update(description.env)  # the monitor in this process, too
    env = {**os.environ, "ROS_DOMAIN_ID": domain_id()}
    discovery = announce(description, env, args.foxglove)
    began = time.monotonic()
    outcome, codes, signalled = fly(description, env, server)
    summary = outcome.summary
    summary.update({"ros_domain_id": env["ROS_DOMAIN_ID"], "discovery": discovery, "process_exit_codes": codes,
                    "launcher_wall_time_s": time.monotonic() - began,
                    "logs": str((description.out / "logs").resolve())})
    write_summary(summary, Path(description.monitor.parameters["summary"]))
    for child in outcome.crashed:
        print(f"swarm run: process {child.name} exited early (code {child.process.returncode}); "
              f"log {child.log_path}:\n{log_tail(child.log_path)}", file=sys.stderr)
    if signalled:
        return 130
    if outcome.reason == REFUSED:
        return EXIT_REFUSED
    return 0 if mission_succeeded(summary) and not outcome.crashed else 1


def fly(description: RunDescription, env: dict[str, str],
        server: DiscoveryServer | None) -> tuple[RunOutcome, dict[str, int | None], bool]:
    """Start every process of the description, follow the run with the monitor in this process, stop them all
    (also on SIGINT/SIGTERM, which end the run); (outcome, exit codes, whether a signal ended it)."""
    from swarm_bringup.run_monitor import monitor_run

    processes = SwarmProcesses(description.out / "logs", env)
    interrupted: dict[str, int | None] = {"signal": None}

    def on_signal(signum: int, _frame: object) -> None:
        interrupted["signal"] = signum

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        for spec in description.processes:
            processes.start(spec)
        live = sys.stdout.isatty() and description.monitor.parameters["status_period"] > 0  # else plain lines
        outcome = monitor_run({**description.monitor.parameters, "status_live": live}, processes,
                              interrupted=interrupted)
    finally:
        codes: dict[str, int | None] = dict(processes.stop(description.stop_groups()))
        if server is not None:
            codes["discovery_server"] = server.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return outcome, codes, interrupted["signal"] is not None


def domain_id() -> str:
    """The caller's ROS_DOMAIN_ID (0 when unset): every process of the run uses it."""
    return os.environ.get("ROS_DOMAIN_ID", "0")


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


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    args.command_line = shlex.join(["swarm", *argv])
    try:
        return run(args)
    except ScenarioError as error:
        print(f"swarm: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
