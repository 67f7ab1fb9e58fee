"""The latency probe of the runtime benchmark: its own rclpy process, matching states and commands by stamp."""

from __future__ import annotations

import argparse
import json
import math
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np

from swarm_analysis.bench.runtime.cases import id_list
from swarm_bringup.cli_args import positive_float

# ---- the probe (its own process) ----------------------------------------------------------------

def latency_stats(values: list[float]) -> dict[str, Any]:
    if not values:
        return {"n": 0}
    a = np.asarray(values) * 1e3
    return {"n": int(a.size), "mean_ms": float(a.mean()), "median_ms": float(np.median(a)),
            "p05_ms": float(np.percentile(a, 5)), "p95_ms": float(np.percentile(a, 95)),
            "p99_ms": float(np.percentile(a, 99)), "min_ms": float(a.min()), "max_ms": float(a.max())}


def probe_main(argv: list[str]) -> int:
    """``probe --uavs 0,4,8 [--status-uavs ...] [--control FILE] --out FILE``: runs until SIGINT/SIGTERM.

    Matches /uavN/state and /uavN/cmd_accel (``--batched``: the same UAVs in /swarm/states and
    /swarm/commands) by stamp (latency), records the clock (wall, stamp)
    series, reads /uavN/formation_status, and when FILE appears sets world_sim's
    real_time_factor to the number written in it (then deletes FILE).
    """
    parser = argparse.ArgumentParser(prog="swarm bench runtime probe",
                                     description="state->command latency probe (runs until SIGINT/SIGTERM)")
    parser.add_argument("--uavs", type=id_list, default=[0], help="UAV ids whose state/cmd_accel are matched")
    parser.add_argument("--status-uavs", type=id_list, default=[], help="UAV ids whose formation_status is read")
    parser.add_argument("--control", type=Path, default=None, help="file with a new real-time factor to set")
    parser.add_argument("--out", type=Path, required=True, help="JSON result file")
    parser.add_argument("--batched", action="store_true",
                        help="match /swarm/states and /swarm/commands (the agents' topics when grouped)")
    parser.add_argument("--max-wall", type=positive_float, default=3600.0, help="stop after this many s")
    args = parser.parse_args(argv)

    import rclpy
    from geometry_msgs.msg import AccelStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    import swarm_topics as topics
    from swarm_msgs.msg import FormationStatus, SwarmCommand, SwarmState, UavState

    stop = {"flag": False}

    def on_signal(_signum: int, _frame: object) -> None:
        stop["flag"] = True

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    node = Node("bench_probe")
    seen: dict[int, dict[int, float]] = {u: {} for u in args.uavs}  # stamp ns -> wall receipt of the state
    early: dict[int, dict[int, float]] = {u: {} for u in args.uavs}  # command before its state
    matched: dict[int, set[int]] = {u: set() for u in args.uavs}
    latency: dict[int, list[tuple[float, float]]] = {u: [] for u in args.uavs}  # (wall of the match, s)
    counts = {"states": dict.fromkeys(args.uavs, 0), "commands": dict.fromkeys(args.uavs, 0),
              "unmatched_commands": 0, "commands_before_state": 0, "duplicate_commands": 0}
    clock: list[tuple[float, float]] = []  # (wall receipt, stamp s) of every newer stamp seen
    rtf_changes: list[dict[str, Any]] = []
    status: dict[int, dict[str, Any]] = {u: {"n": 0, "heard": [], "last": None} for u in args.status_uavs}

    def stamp_ns(msg: Any) -> int:
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_state(msg: UavState, uav: int) -> None:
        now, key = time.monotonic(), stamp_ns(msg)
        counts["states"][uav] += 1
        if key <= 0 or key in seen[uav]:
            return
        seen[uav][key] = now
        if not clock:
            print(f"clock started {now:.6f}", flush=True)
        if not clock or key * 1e-9 > clock[-1][1]:
            clock.append((now, key * 1e-9))
        if key in early[uav]:
            latency[uav].append((now, early[uav].pop(key) - now))
            matched[uav].add(key)

    def on_command(msg: AccelStamped, uav: int) -> None:
        now, key = time.monotonic(), stamp_ns(msg)
        counts["commands"][uav] += 1
        if key <= 0:
            return
        if key in matched[uav]:
            counts["duplicate_commands"] += 1
        elif key in seen[uav]:
            latency[uav].append((now, now - seen[uav][key]))
            matched[uav].add(key)
        else:
            early[uav][key] = now

    def on_status(msg: FormationStatus, uav: int) -> None:
        entry = status[uav]
        if math.isfinite(msg.formation_error):
            entry["n"] += 1
            entry["heard"].append(len(msg.neighbours_heard))
        entry["last"] = {"stamp": stamp_ns(msg) * 1e-9, "consensus_delay": msg.consensus_delay,
                         "dropped_invalid": msg.dropped_invalid, "dropped_unknown_id": msg.dropped_unknown_id,
                         "dropped_stale": msg.dropped_stale, "dropped_injected_loss": msg.dropped_injected_loss,
                         "plans_rejected": msg.plans_rejected}

    def on_swarm_states(msg: SwarmState) -> None:  # (the stamp of the instant is the header's)
        for uav_id in msg.uav_ids:
            if uav_id in seen:
                on_state(msg, int(uav_id))

    def on_swarm_command(msg: SwarmCommand) -> None:
        for uav_id in msg.uav_ids:
            if uav_id in seen:
                on_command(msg, int(uav_id))

    if args.batched:
        node.create_subscription(SwarmState, topics.SWARM_STATES, on_swarm_states, topics.TELEMETRY_QOS)
        node.create_subscription(SwarmCommand, topics.SWARM_COMMANDS, on_swarm_command, topics.TELEMETRY_QOS)
    for uav in args.uavs if not args.batched else ():
        node.create_subscription(UavState, topics.uav_state(uav), lambda m, u=uav: on_state(m, u),
                                 topics.TELEMETRY_QOS)
        node.create_subscription(AccelStamped, topics.uav_command(uav), lambda m, u=uav: on_command(m, u),
                                 topics.TELEMETRY_QOS)
    for uav in args.status_uavs:
        node.create_subscription(FormationStatus, topics.uav_formation_status(uav),
                                 lambda m, u=uav: on_status(m, u), topics.TELEMETRY_QOS)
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

    executor = EventsExecutor()  # (the probe is in the measured machine: its CPU is the run's)
    executor.add_node(node)
    print("probe ready", flush=True)
    began = time.monotonic()
    try:
        while not stop["flag"] and time.monotonic() - began < args.max_wall:
            executor.spin_once(timeout_sec=0.05)
            if args.control is not None and args.control.is_file():
                try:
                    value = float(args.control.read_text())
                except ValueError:
                    value = None
                args.control.unlink(missing_ok=True)
                if value is not None and math.isfinite(value) and value > 0:
                    set_rtf(value)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    for uav in args.uavs:
        counts["unmatched_commands"] += len(early[uav])
        counts["commands_before_state"] += sum(1 for _, v in latency[uav] if v < 0)
    every = [v for values in latency.values() for _, v in values]
    result = {
        "uavs": args.uavs, "counts": counts, "rtf_changes": rtf_changes,
        "first_state_wall": clock[0][0] if clock else None,
        "latency": {"all": latency_stats(every),
                    **{str(u): latency_stats([v for _, v in lat]) for u, lat in latency.items()}},
        "latency_raw": {str(u): v for u, v in latency.items()}, "clock": clock,
        "status": {str(u): {"n": s["n"], "mean_neighbours_heard": float(np.mean(s["heard"])) if s["heard"] else None,
                            "last": s["last"]} for u, s in status.items()},
    }
    args.out.write_text(json.dumps(result) + "\n")
    return 0


