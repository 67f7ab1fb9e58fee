"""Run metrics from time series of UAV states, the same for a live run and for a recorded bag.

Input: a RunTrace (state samples on a common time grid, formation-status samples, plan ids) and
the scenario. The clearance rules are the simulator's own (world_sim.safety).

Formation metrics, from the agents' formation status: the slot error |ξ_m| with ξ_m = x_m − ref_m(t)
the deviation from the planned slot (what each UAV's own tracking sees); the neighbour-relative
error |(x_m − x_n) − r_mn(t)| = |ξ_m − ξ_n| over the formation graph's edges, and each follower's
leader-relative error |ξ_m − ξ_L| (what the formation looks like: a swarm that is late as a whole
but keeps its shape has small relative errors). The relative errors pair the statuses of equal
stamp (the agents report at the same simulated instants).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uav_agent.formation_config import FormationConfig
from world_sim import safety
from world_sim.scenario import Scenario
from world_sim.simulation import MODE_ARRIVED, MODE_COLLIDED


@dataclass
class RunTrace:
    """State samples: times (T,), positions (T, N, 3), modes (T, N), in the scenario's UAV order."""

    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    modes: NDArray[np.uint8]
    formation_errors: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))  # (F,) m, all UAVs
    formation_times: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))  # (F,) s
    deviation_times: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))  # (S,) s
    deviations: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 3)))  # (S, N, 3) ξ, nan: none
    plan_ids: tuple[int, ...] = ()
    wall_time: float = float("nan")
    filter_activity: dict[int, tuple[int, int, int, float]] = field(default_factory=dict)  # uav id: counts, peak
    fallback_times: tuple[float, ...] = ()  # s, the fallback instants the statuses reported


class TraceBuilder:
    """Collects per-UAV state messages into synchronous rows (the world stamps all UAVs alike)."""

    def __init__(self, uav_ids: list[int]) -> None:
        self.index = {uav_id: i for i, uav_id in enumerate(uav_ids)}
        self.rows: dict[float, tuple[NDArray, NDArray]] = {}
        self.formation: list[tuple[float, float]] = []
        self.deviations: dict[float, NDArray] = {}
        self.plan_ids: list[int] = []
        self.filter_activity: dict[int, tuple[int, int, int, float]] = {}
        self.fallback_times: set[float] = set()

    def add_safety(self, uav_id: int, commands: int, changes: int, fallbacks: int, max_deviation: float,
                   last_fallback: float) -> None:
        """A formation status's safety filter counts (the newest per UAV wins: they only grow)."""
        if uav_id in self.index and commands >= self.filter_activity.get(uav_id, (0,))[0]:
            self.filter_activity[uav_id] = (commands, changes, fallbacks, max_deviation)
        if np.isfinite(last_fallback):
            self.fallback_times.add(float(last_fallback))

    def add_state(self, time: float, uav_id: int, position: tuple[float, float, float], mode: int) -> None:
        """One UAV's state (ids outside the scenario ignored)."""
        self.add_states(time, [uav_id], np.reshape(position, (1, 3)), [mode])

    def add_states(self, time: float, uav_ids: ArrayLike, positions: ArrayLike, modes: ArrayLike) -> None:
        """Several UAVs' states of one stamp (ids outside the scenario ignored)."""
        known = [(row, self.index[uav_id]) for row, uav_id in enumerate(np.asarray(uav_ids).tolist())
                 if uav_id in self.index]
        if not known:
            return
        rows, columns = np.array(known).T
        stored_positions, stored_modes = self.rows.setdefault(
            time, (np.full((len(self.index), 3), np.nan), np.zeros(len(self.index), dtype=np.uint8)))
        stored_positions[columns] = np.asarray(positions, dtype=float)[rows]
        stored_modes[columns] = np.asarray(modes)[rows]

    def add_formation(self, time: float, error: float, uav_id: int | None = None,
                      deviation: tuple[float, float, float] | None = None) -> None:
        """A formation status: the slot error and (optional) the deviation vector ξ of one UAV."""
        self.formation.append((time, error))
        if uav_id in self.index and deviation is not None and np.all(np.isfinite(deviation)):
            row = self.deviations.setdefault(time, np.full((len(self.index), 3), np.nan))
            row[self.index[uav_id]] = deviation

    def add_plan(self, plan_id: int) -> None:
        if plan_id not in self.plan_ids:
            self.plan_ids.append(plan_id)

    def latest_modes(self) -> NDArray[np.uint8] | None:
        """Modes of the newest complete row, or None."""
        for time in sorted(self.rows, reverse=True):
            positions, modes = self.rows[time]
            if not np.isnan(positions).any():
                return modes
        return None

    def build(self, wall_time: float = float("nan"), until: float = np.inf) -> RunTrace:
        """Rows up to ``until`` where every UAV was seen, in time order (incomplete rows are dropped);
        formation samples in (time, value) order, whatever order they arrived in."""
        times = np.array(sorted(t for t in self.rows if t <= until))
        complete = [t for t in times if not np.isnan(self.rows[t][0]).any()]
        positions = np.array([self.rows[t][0] for t in complete]).reshape(-1, len(self.index), 3)
        modes = np.array([self.rows[t][1] for t in complete], dtype=np.uint8).reshape(-1, len(self.index))
        formation = np.array(sorted(sample for sample in self.formation if sample[0] <= until)).reshape(-1, 2)
        stamps = sorted(t for t in self.deviations if t <= until)
        deviations = np.array([self.deviations[t] for t in stamps]).reshape(-1, len(self.index), 3)
        return RunTrace(np.array(complete), positions, modes, formation[:, 1], formation[:, 0],
                        np.array(stamps, dtype=float), deviations, tuple(self.plan_ids), wall_time,
                        dict(self.filter_activity), tuple(sorted(self.fallback_times)))


def formation_graph(config: FormationConfig) -> tuple[list[tuple[int, int]], int | None]:
    """(edges as UAV id pairs, leader id) of a formation config, for :func:`run_metrics`."""
    return [(int(m), int(n)) for m, n, _ in config.graph.edges()], config.leader


def relative_errors(deviations: NDArray, pairs: NDArray) -> NDArray[np.float64]:
    """|ξ_m − ξ_n| = |(x_m − x_n) − r_mn(t)| (m) for index pairs (P, 2) of (S, N, 3) deviations → (S, P)."""
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    return np.linalg.norm(deviations[:, pairs[:, 0]] - deviations[:, pairs[:, 1]], axis=-1)


def relative_formation_metrics(trace: RunTrace, uav_ids: list[int], edges: list[tuple[int, int]],
                               leader: int | None, settle_time: float = 0.0) -> dict[str, float | None]:
    """RMS and max of the neighbour-relative errors over ``edges`` (UAV id pairs) and of the followers'
    leader-relative errors (JSON-ready; None where no pair was reported)."""
    index = {uav_id: i for i, uav_id in enumerate(uav_ids)}
    deviations = trace.deviations[trace.deviation_times >= settle_time]
    out: dict[str, float | None] = {}
    leader_pairs = [(index[m], index[leader]) for m in uav_ids if leader in index and m != leader]
    for name, pairs in (("neighbour", [(index[m], index[n]) for m, n in edges if m in index and n in index]),
                        ("leader", leader_pairs)):
        errors = relative_errors(deviations, pairs).ravel() if pairs and len(deviations) else np.zeros(0)
        errors = errors[np.isfinite(errors)]
        out[f"{name}_relative_rms_m"] = _finite(np.sqrt(np.mean(errors**2))) if len(errors) else None
        out[f"{name}_relative_max_m"] = _finite(errors.max()) if len(errors) else None
    return out


def run_metrics(trace: RunTrace, scenario: Scenario, formation_settle_time: float = 0.0,
                graph: tuple[list[tuple[int, int]], int | None] | None = None) -> dict[str, Any]:
    """Mission outcome and safety figures of a run (JSON-ready); ``graph`` = (edges, leader) of the
    formation adds the relative formation metrics."""
    ids = [int(i) for i in scenario.uav_ids]
    if len(trace.times) == 0:
        return {"uav_ids": ids, "samples": 0, "all_goals_reached": False}
    positions, modes, times = trace.positions, trace.modes, trace.times
    arrived = modes == MODE_ARRIVED
    reached = arrived.any(axis=0)
    first_arrival = np.where(reached, times[np.argmax(arrived, axis=0)], np.nan)
    flown = np.linalg.norm(np.diff(positions, axis=0), axis=2).sum(axis=0)
    counted = ~safety.near_endpoints(scenario, positions)
    terrain = np.where(counted, safety.terrain_clearance(scenario, positions), np.inf)
    obstacle = np.full(len(times), np.inf)
    if len(scenario.static_obstacles):
        obstacle = np.minimum(obstacle, safety.static_clearance(scenario, positions).min(axis=(1, 2)))
    if len(scenario.dynamic_obstacles):
        obstacle = np.minimum(obstacle, safety.dynamic_clearance(scenario, positions, times).min(axis=(1, 2)))
    separation = safety.uav_separations(positions).min(axis=(1, 2)) if len(ids) > 1 else np.full(len(times), np.inf)
    fence = safety.geofence_margin(scenario, positions).min(axis=1)
    settled = trace.formation_times >= formation_settle_time
    formation = trace.formation_errors[settled]
    sim_time = float(times[-1] - times[0])
    return {
        "uav_ids": ids,
        "samples": len(times),
        "all_goals_reached": bool(reached.all()),
        "goals_reached": {str(i): bool(r) for i, r in zip(ids, reached, strict=True)},
        "collided": {str(i): bool(c) for i, c in zip(ids, (modes == MODE_COLLIDED).any(axis=0), strict=True)},
        "arrival_time_s": {str(i): _finite(t) for i, t in zip(ids, first_arrival, strict=True)},
        "flown_length_m": {str(i): float(f) for i, f in zip(ids, flown, strict=True)},
        "total_flown_length_km": float(flown.sum() / 1000.0),
        "min_uav_separation_m": _finite(separation.min()),
        "min_terrain_clearance_m": _finite(terrain.min()),
        "min_obstacle_clearance_m": _finite(obstacle.min()),
        "safety": safety_block(trace, scenario, {"terrain": terrain.min(axis=1), "obstacle": obstacle,
                                                 "separation": separation, "geofence": fence}),
        "formation_rms_error_m": _finite(np.sqrt(np.mean(formation**2))) if len(formation) else None,
        "formation_max_error_m": _finite(formation.max()) if len(formation) else None,
        **(relative_formation_metrics(trace, ids, *graph, settle_time=formation_settle_time) if graph else {}),
        "replans": max(len(trace.plan_ids) - 1, 0),
        "sim_time_s": sim_time,
        "wall_time_s": _finite(trace.wall_time),
        "real_time_factor": _finite(sim_time / trace.wall_time) if trace.wall_time > 0 else None,
    }


def safety_block(trace: RunTrace, scenario: Scenario, clearances: dict[str, NDArray]) -> dict[str, Any]:
    """Per limit (terrain_clearance, obstacle_distance, uav_distance, the geofence at 0): the smallest
    margin (clearance − limit, m), how many times the swarm went below it (each entry counted once)
    and for how long (s); and the safety filter's activity from the formation statuses."""
    limits = {"terrain": scenario.safety.terrain, "obstacle": scenario.safety.obstacle,
              "separation": scenario.safety.uav, "geofence": 0.0}
    steps = np.diff(trace.times, append=trace.times[-1])
    block: dict[str, Any] = {}
    for name, limit in limits.items():
        margin = clearances[name] - limit
        below = margin < 0
        block[name] = {"limit_m": float(limit), "min_margin_m": _finite(margin.min()),
                       "breaches": int(np.count_nonzero(below & ~np.concatenate([[False], below[:-1]]))),
                       "time_below_s": float(steps[below].sum())}
    counts = np.array([trace.filter_activity[i][:3] for i in sorted(trace.filter_activity)]).reshape(-1, 3)
    commands, changes, fallbacks = (int(c) for c in counts.sum(axis=0))
    block["filter"] = {
        "agents_reporting": len(trace.filter_activity), "commands": commands, "changed": changes,
        "changed_fraction": changes / commands if commands else None, "fallbacks": fallbacks,
        "largest_change_m_s2": max((a[3] for a in trace.filter_activity.values()), default=None),
        "fallback_instants_s": list(trace.fallback_times)}
    return block


def _finite(value: float) -> float | None:
    value = float(value)
    return value if np.isfinite(value) else None
