"""Report of a recorded run, from the bag alone (``./scripts/swarm report DIR/bag``).

The bag holds the scenario text (/world/scenario), the UAV states, formation status, plans and
planner progress; the metrics are swarm_bringup.run_metrics' (the same as the live summary) and the
figures: flown vs planned paths over the terrain, formation error vs time, the leader- and
neighbour-relative formation errors vs time (with the run's formation config), minimum separation
vs time, planner convergence and the fractional order beta; and ``report.html``, one self-contained
page of it all with the events of /world/events (swarm_analysis.report_html).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.highlevel import AnyReader

from swarm_bringup.run_metrics import RunTrace, TraceBuilder, formation_graph, run_metrics
from uav_agent.formation_config import ConfigError, load_config
from world_sim.health import EVENT_KINDS
from world_sim.scenario import Scenario, parse_scenario


@dataclass
class BagContents:
    """What a report needs, decoded from a bag."""

    scenario: Scenario
    trace: RunTrace
    topic_counts: dict[str, int]
    plans: list[dict] = field(default_factory=list)  # plan_id, algorithm, paths [(P, 3)], stamp
    progress: list[dict] = field(default_factory=list)  # plan_id, uav_id, iteration, best_fitness, beta, ...
    formation: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)  # /world/events: time_s, kind (a name), uav_id, ...
    run_record: dict = field(default_factory=dict)  # /world/run: the command line and settings (older bags: none)



def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def plan_cost(cost: Any) -> dict[str, Any]:
    """A recorded swarm_msgs/PathCost as JSON: feasibility and the diagnosis (issue #24's fields; a bag
    recorded before them has none, read as an empty diagnosis)."""
    fields = ("violation_kinds", "violation_legs", "violation_amounts", "violation_others")
    kinds, legs, amounts, others = (list(getattr(cost, name, [])) for name in fields)
    return {"uav_id": int(cost.uav_id), "feasible": bool(cost.feasible),
            "violations": [{"kind": str(kind), "leg": int(leg), "amount": float(amount), "other": int(other)}
                           for kind, leg, amount, other in zip(kinds, legs, amounts, others, strict=True)]}


def plan_diagnosis(plans: list[dict]) -> list[dict[str, Any]]:
    """Per recorded plan: its id, algorithm, feasible UAVs and the infeasible UAVs' diagnosis."""
    return [{"plan_id": plan["plan_id"], "algorithm": plan["algorithm"], "reason": plan.get("reason", ""),
             "feasible_uavs": sum(cost["feasible"] for cost in plan["costs"]), "uavs": len(plan["costs"]),
             "infeasible": {str(cost["uav_id"]): cost["violations"] for cost in plan["costs"] if not cost["feasible"]}}
            for plan in plans]


def _add_formation_status(contents: BagContents, builder: TraceBuilder, msg: Any) -> None:
    t = _seconds(msg.header.stamp)
    deviation = getattr(msg, "plan_deviation", None)  # bags recorded before it existed lack it
    if np.isfinite(msg.formation_error):  # as the live monitor: NaN before the UAV has a slot
        builder.add_formation(t, msg.formation_error, msg.uav_id,
                              None if deviation is None else (deviation.x, deviation.y, deviation.z))
        contents.formation.setdefault(msg.uav_id, []).append((t, msg.formation_error))
    if getattr(msg, "safety_active", False):  # bags recorded before the safety filter lack it
        builder.add_safety(msg.uav_id, msg.safety_commands, msg.safety_changes, msg.safety_fallbacks,
                           msg.safety_max_deviation, msg.safety_last_fallback)


def _add_message(contents: BagContents, builder: TraceBuilder, topic: str, msg: Any) -> None:
    """One decoded message of a swarm topic into the trace and the contents."""
    if topic.endswith("/state"):
        p = msg.position
        builder.add_state(_seconds(msg.header.stamp), msg.uav_id, (p.x, p.y, p.z), msg.mode)
    elif topic.endswith("/formation_status"):
        _add_formation_status(contents, builder, msg)
    elif topic == "/world/run":
        contents.run_record = json.loads(msg.data)
    elif topic == "/world/events":
        kind = int(msg.kind)
        contents.events.append({
            "time_s": _seconds(msg.header.stamp), "kind": EVENT_KINDS[kind] if kind < len(EVENT_KINDS) else str(kind),
            "uav_id": int(msg.uav_id), "other_id": int(msg.other_id), "distance": float(msg.distance),
            "threshold": float(msg.threshold), "constraint": str(getattr(msg, "constraint", "")),
            "leg": int(getattr(msg, "leg", -1))})
    elif topic == "/swarm/plan":
        builder.add_plan(msg.plan_id)
        contents.plans.append({
            "plan_id": msg.plan_id, "algorithm": msg.algorithm, "uav_ids": list(msg.uav_ids),
            "reason": str(getattr(msg, "reason", "")),  # bags recorded before it lack it
            "paths": [np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z] for q in path.poses])
                      for path in msg.paths],
            "costs": [plan_cost(cost) for cost in msg.costs]})
    else:
        contents.progress.append({"plan_id": msg.plan_id, "uav_id": msg.uav_id, "iteration": msg.iteration,
                                  "best_fitness": msg.best_fitness, "beta": msg.fractional_order,
                                  "length": msg.length, "terrain": msg.terrain, "collision": msg.collision})


def read_bag(bag: Path) -> BagContents:
    """Decode the swarm topics of a bag (types from the bag's own message definitions)."""
    from swarm_bringup.recorder_node import swarm_typestore

    with AnyReader([Path(bag)], default_typestore=swarm_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        scenario_conns = [c for c in reader.connections if c.topic == "/world/scenario"]
        if not scenario_conns:
            raise ValueError(f"{bag}: no /world/scenario topic, cannot reconstruct the scenario")
        text = None
        for connection, _, raw in reader.messages(connections=scenario_conns):
            text = reader.deserialize(raw, connection.msgtype).data
        if text is None:
            raise ValueError(f"{bag}: /world/scenario has no message, cannot reconstruct the scenario")
        scenario = parse_scenario(yaml.safe_load(text), f"{bag}:/world/scenario")
        builder = TraceBuilder([int(i) for i in scenario.uav_ids])
        contents = BagContents(scenario, RunTrace(np.zeros(0), np.zeros((0, 0, 3)), np.zeros((0, 0))), counts)
        wanted = [c for c in reader.connections if c.topic.endswith(("/state", "/formation_status"))
                  or c.topic in ("/swarm/plan", "/swarm/planner_progress", "/world/events", "/world/run")]
        for connection, _, raw in reader.messages(connections=wanted):
            _add_message(contents, builder, connection.topic, reader.deserialize(raw, connection.msgtype))
    contents.trace = builder.build()
    return contents


def make_report(bag: Path, out: Path | None = None, formation: Path | None = None) -> Path:
    """Write summary.json, the figures and report.html of a bag into ``out`` (default: <bag>/../report);
    with the run's ``formation`` config (default: <bag>/../formation.yaml, which ``run`` writes, if
    there) also the neighbour- and leader-relative formation metrics."""
    from swarm_analysis.report_figures import write_report_figures
    from swarm_analysis.report_html import html_report

    out = Path(out) if out is not None else Path(bag).parent / "report"
    out.mkdir(parents=True, exist_ok=True)
    contents = read_bag(Path(bag))
    if formation is None and (Path(bag).parent / "formation.yaml").is_file():
        formation = Path(bag).parent / "formation.yaml"
    graph = formation_graph(load_config(formation)) if formation is not None else None
    summary = run_metrics(contents.trace, contents.scenario, graph=graph)
    summary["topic_counts"] = contents.topic_counts
    summary["plans"] = plan_diagnosis(contents.plans)
    summary["bag"] = str(Path(bag).resolve())
    summary.setdefault("scenario", contents.scenario.name)
    summary["run_record"] = contents.run_record
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    write_report_figures(contents, out, graph)
    (out / "report.html").write_text(html_report(summary, out, contents.events,
                                                 contents.run_record.get("command") or None))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="swarm_report", description="Metrics and figures from a recorded bag.")
    parser.add_argument("bag", type=Path)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--formation", type=Path, default=None,
                        help="the run's formation config (default: formation.yaml beside the bag, if there)")
    args = parser.parse_args(argv)
    if not args.bag.is_dir() or not (args.bag / "metadata.yaml").is_file():
        print(f"swarm_report: {args.bag}: not a rosbag2 folder (no metadata.yaml)", file=sys.stderr)
        return 2
    try:
        if args.formation is not None:
            load_config(args.formation)
    except ConfigError as error:
        print(f"swarm_report: --formation: {error}", file=sys.stderr)
        return 2
    print(f"swarm_report: written to {make_report(args.bag, args.out, args.formation)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
