"""The latency probe of the runtime benchmark: its own rclpy process, matching states and commands by stamp."""

from __future__ import annotations

import argparse
import json
import math
import signal
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from swarm_analysis.bench.runtime.cases import id_list
from swarm_bringup.cli_args import positive_float

if TYPE_CHECKING:
    from rclpy.executors import Executor
    from rclpy.node import Node

# ---- what the probe records (pure: receipt times passed in) ---------------------------------------

def latency_stats(values: list[float]) -> dict[str, Any]:
    """Count, mean, median, 5/95/99th percentiles, min and max of latencies ``values`` (s), in ms."""
    if not values:
        return {"n": 0}
    a = np.asarray(values) * 1e3
    return {"n": int(a.size), "mean_ms": float(a.mean()), "median_ms": float(np.median(a)),
            "p05_ms": float(np.percentile(a, 5)), "p95_ms": float(np.percentile(a, 95)),
            "p99_ms": float(np.percentile(a, 99)), "min_ms": float(a.min()), "max_ms": float(a.max())}


class ProbeRecord:
    """States and commands of the probed UAVs matched by stamp, the clock series and formation statuses.

    Stamps are integer ns (0: the clock held before the start, ignored); ``now`` is the wall receipt
    time (s, monotonic). A latency is command receipt - state receipt, negative when the command
    came first.
    """

    def __init__(self, uavs: list[int], status_uavs: list[int]) -> None:
        self.uavs = uavs
        self.seen: dict[int, dict[int, float]] = {u: {} for u in uavs}  # stamp ns -> wall receipt of the state
        self.early: dict[int, dict[int, float]] = {u: {} for u in uavs}  # command before its state
        self.matched: dict[int, set[int]] = {u: set() for u in uavs}
        self.latency: dict[int, list[tuple[float, float]]] = {u: [] for u in uavs}  # (wall of the match, s)
        self.counts: dict[str, Any] = {"states": dict.fromkeys(uavs, 0), "commands": dict.fromkeys(uavs, 0),
                                       "unmatched_commands": 0, "commands_before_state": 0, "duplicate_commands": 0}
        self.clock: list[tuple[float, float]] = []  # (wall receipt, stamp s) of every newer stamp seen
        self.status: dict[int, dict[str, Any]] = {u: {"n": 0, "heard": [], "last": None} for u in status_uavs}

    def on_state(self, uav: int, stamp: int, now: float) -> bool:
        """A state of ``uav``; True when it is the first one of the clock (the clock started)."""
        self.counts["states"][uav] += 1
        if stamp <= 0 or stamp in self.seen[uav]:
            return False
        self.seen[uav][stamp] = now
        started = not self.clock
        if started or stamp * 1e-9 > self.clock[-1][1]:
            self.clock.append((now, stamp * 1e-9))
        if stamp in self.early[uav]:
            self.latency[uav].append((now, self.early[uav].pop(stamp) - now))
            self.matched[uav].add(stamp)
        return started

    def on_command(self, uav: int, stamp: int, now: float) -> None:
        """A command of ``uav``: matched with its state, counted as a duplicate, or kept until the state."""
        self.counts["commands"][uav] += 1
        if stamp <= 0:
            return
        if stamp in self.matched[uav]:
            self.counts["duplicate_commands"] += 1
        elif stamp in self.seen[uav]:
            self.latency[uav].append((now, now - self.seen[uav][stamp]))
            self.matched[uav].add(stamp)
        else:
            self.early[uav][stamp] = now

    def on_status(self, uav: int, formation_error: float, neighbours_heard: int, last: dict[str, Any]) -> None:
        """A formation status of ``uav``: sampled when its error is finite; ``last`` kept either way."""
        entry = self.status[uav]
        if math.isfinite(formation_error):
            entry["n"] += 1
            entry["heard"].append(neighbours_heard)
        entry["last"] = last

    def result(self, rtf_changes: list[dict[str, Any]]) -> dict[str, Any]:
        """The probe's JSON result (counts completed with the unmatched and early commands)."""
        for uav in self.uavs:
            self.counts["unmatched_commands"] += len(self.early[uav])
            self.counts["commands_before_state"] += sum(1 for _, v in self.latency[uav] if v < 0)
        every = [v for values in self.latency.values() for _, v in values]
        return {
            "uavs": self.uavs, "counts": self.counts, "rtf_changes": rtf_changes,
            "first_state_wall": self.clock[0][0] if self.clock else None,
            "latency": {"all": latency_stats(every),
                        **{str(u): latency_stats([v for _, v in lat]) for u, lat in self.latency.items()}},
            "latency_raw": {str(u): v for u, v in self.latency.items()}, "clock": self.clock,
            "status": {str(u): {"n": s["n"],
                                "mean_neighbours_heard": float(np.mean(s["heard"])) if s["heard"] else None,
                                "last": s["last"]} for u, s in self.status.items()},
        }


def read_control(path: Path | None) -> float | None:
    """The real-time factor written in the control file (then deleted); None without a valid one (> 0)."""
    if path is None or not path.is_file():
        return None
    try:
        value: float | None = float(path.read_text())
    except ValueError:
        value = None
    path.unlink(missing_ok=True)
    if value is not None and math.isfinite(value) and value > 0:
        return value
    return None


# ---- the probe (its own process) ----------------------------------------------------------------

def probe_arguments(argv: list[str]) -> argparse.Namespace:
    """The probe's command line."""
    parser = argparse.ArgumentParser(prog="swarm bench runtime probe",
                                     description="state->command latency probe (runs until SIGINT/SIGTERM)")
    parser.add_argument("--uavs", type=id_list, default=[0], help="UAV ids whose state/cmd_accel are matched")
    parser.add_argument("--status-uavs", type=id_list, default=[], help="UAV ids whose formation_status is read")
    parser.add_argument("--control", type=Path, default=None, help="file with a new real-time factor to set")
    parser.add_argument("--out", type=Path, required=True, help="JSON result file")
    parser.add_argument("--batched", action="store_true",
                        help="match /swarm/states and /swarm/commands (the agents' topics when grouped)")
    parser.add_argument("--max-wall", type=positive_float, default=3600.0, help="stop after this many s")
    return parser.parse_args(argv)


def stamp_ns(msg: Any) -> int:
    """The header stamp of ``msg`` in integer ns."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class ProbeCallbacks:
    """The probe node's subscription callbacks: each message handed to a ProbeRecord with its wall receipt time."""

    def __init__(self, record: ProbeRecord) -> None:
        self.record = record

    def on_state(self, msg: Any, uav: int) -> None:
        """A UavState (or a SwarmState holding ``uav``); prints the clock start."""
        now = time.monotonic()
        if self.record.on_state(uav, stamp_ns(msg), now):
            print(f"clock started {now:.6f}", flush=True)

    def on_command(self, msg: Any, uav: int) -> None:
        """An AccelStamped (or a SwarmCommand holding ``uav``)."""
        self.record.on_command(uav, stamp_ns(msg), time.monotonic())

    def on_status(self, msg: Any, uav: int) -> None:
        """A FormationStatus of ``uav``."""
        self.record.on_status(uav, msg.formation_error, len(msg.neighbours_heard), {
            "stamp": stamp_ns(msg) * 1e-9, "consensus_delay": msg.consensus_delay,
            "dropped_invalid": msg.dropped_invalid, "dropped_unknown_id": msg.dropped_unknown_id,
            "dropped_stale": msg.dropped_stale, "dropped_injected_loss": msg.dropped_injected_loss,
            "plans_rejected": msg.plans_rejected})

    def on_swarm_states(self, msg: Any) -> None:
        """A SwarmState: the probed UAVs in it (the stamp of the instant is the header's)."""
        for uav_id in msg.uav_ids:
            if uav_id in self.record.seen:
                self.on_state(msg, int(uav_id))

    def on_swarm_commands(self, msg: Any) -> None:
        """A SwarmCommand: the probed UAVs in it."""
        for uav_id in msg.uav_ids:
            if uav_id in self.record.seen:
                self.on_command(msg, int(uav_id))


def subscribe(node: Node, callbacks: ProbeCallbacks, args: argparse.Namespace) -> None:
    """The probe's subscriptions: states and commands (per UAV or batched), formation statuses."""
    from geometry_msgs.msg import AccelStamped

    import swarm_topics as topics
    from swarm_msgs.msg import FormationStatus, SwarmCommand, SwarmState, UavState

    if args.batched:
        node.create_subscription(SwarmState, topics.SWARM_STATES, callbacks.on_swarm_states, topics.TELEMETRY_QOS)
        node.create_subscription(SwarmCommand, topics.SWARM_COMMANDS, callbacks.on_swarm_commands,
                                 topics.TELEMETRY_QOS)
    for uav in args.uavs if not args.batched else ():
        node.create_subscription(UavState, topics.uav_state(uav), partial(callbacks.on_state, uav=uav),
                                 topics.TELEMETRY_QOS)
        node.create_subscription(AccelStamped, topics.uav_command(uav), partial(callbacks.on_command, uav=uav),
                                 topics.TELEMETRY_QOS)
    for uav in args.status_uavs:
        node.create_subscription(FormationStatus, topics.uav_formation_status(uav),
                                 partial(callbacks.on_status, uav=uav), topics.TELEMETRY_QOS)


def rtf_setter(node: Node, rtf_changes: list[dict[str, Any]]) -> Callable[[float], None]:
    """A function setting world_sim's real_time_factor, each request and its answer logged in ``rtf_changes``."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    world_parameters = node.create_client(SetParameters, "/world_sim/set_parameters")

    def set_rtf(value: float) -> None:
        change = {"rtf": value, "sent_wall": time.monotonic(), "ack_wall": None, "successful": None}
        rtf_changes.append(change)
        request = SetParameters.Request(parameters=[Parameter(name="real_time_factor", value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))])

        def done(future: Any) -> None:
            change["ack_wall"] = time.monotonic()
            result = future.result()
            change["successful"] = bool(result and result.results and result.results[0].successful)
            print(f"rtf set {value:g} at {change['ack_wall']:.6f} ok={change['successful']}", flush=True)

        world_parameters.call_async(request).add_done_callback(done)

    return set_rtf


def control_loop(executor: Executor, args: argparse.Namespace, set_rtf: Callable[[float], None],
                 stopped: Callable[[], bool]) -> None:
    """Spin until ``stopped()`` or ``--max-wall`` s, setting every real-time factor the control file asks for."""
    began = time.monotonic()
    while not stopped() and time.monotonic() - began < args.max_wall:
        executor.spin_once(timeout_sec=0.05)
        value = read_control(args.control)
        if value is not None:
            set_rtf(value)


def probe_main(argv: list[str]) -> int:
    """``probe --uavs 0,4,8 [--status-uavs ...] [--control FILE] --out FILE``: runs until SIGINT/SIGTERM.

    Matches /uavN/state and /uavN/cmd_accel (``--batched``: the same UAVs in /swarm/states and
    /swarm/commands) by stamp (latency), records the clock (wall, stamp)
    series, reads /uavN/formation_status, and when FILE appears sets world_sim's
    real_time_factor to the number written in it (then deletes FILE).
    """
    args = probe_arguments(argv)

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    stop = {"flag": False}

    def on_signal(_signum: int, _frame: object) -> None:
        stop["flag"] = True

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    node = Node("bench_probe")
    record = ProbeRecord(args.uavs, args.status_uavs)
    rtf_changes: list[dict[str, Any]] = []
    subscribe(node, ProbeCallbacks(record), args)
    set_rtf = rtf_setter(node, rtf_changes)
    executor = EventsExecutor()  # (the probe is in the measured machine: its CPU is the run's)
    executor.add_node(node)
    print("probe ready", flush=True)
    try:
        control_loop(executor, args, set_rtf, lambda: stop["flag"])
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    args.out.write_text(json.dumps(record.result(rtf_changes)) + "\n")
    return 0
