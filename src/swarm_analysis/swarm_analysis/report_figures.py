"""Figures of a recorded run (used by swarm_analysis.report): flown vs planned paths over the
terrain (3-D and top-down), formation error vs time, minimum separation and terrain clearance vs
time, planner convergence and beta."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm_analysis.figures import (
    plot_convergence,
    plot_obstacles,
    plot_paths_3d,
    plot_series,
    plot_time_series,
    save_figure,
)
from swarm_bringup.run_metrics import relative_errors
from world_sim import safety


def relative_series(trace, ids: list[int], edges: list[tuple[int, int]], leader: int | None) -> dict[str, tuple]:
    """Leader-relative error per follower and the max neighbour-relative error, as time series."""
    index = {uav_id: k for k, uav_id in enumerate(ids)}
    times, series = trace.deviation_times, {}
    if leader in index:
        for uav_id in ids:
            if uav_id != leader:
                error = relative_errors(trace.deviations, [(index[uav_id], index[leader])])[:, 0]
                series[f"UAV {uav_id} to leader"] = (times, error)
    pairs = [(index[m], index[n]) for m, n in edges if m in index and n in index]
    if pairs:
        errors = relative_errors(trace.deviations, pairs)
        finite = np.isfinite(errors).any(axis=1)
        series["max over graph edges"] = (times[finite], np.nanmax(errors[finite], axis=1))
    return series


def write_report_figures(contents, out: Path, graph: tuple[list[tuple[int, int]], int | None] | None = None
                         ) -> list[Path]:
    """paths_3d, paths_top, formation_error, relative_formation_error (with ``graph`` = (edges, leader)),
    separation, terrain_clearance, convergence and beta PNGs of a decoded bag."""
    scenario, trace = contents.scenario, contents.trace
    ids = [int(i) for i in scenario.uav_ids]
    written = []
    paths = {f"flown {i}": trace.positions[:, k] for k, i in enumerate(ids)}
    if contents.plans:
        first = contents.plans[0]
        paths.update({f"plan {i}": path for i, path in zip(first["uav_ids"], first["paths"], strict=True)})
    tracks = {}
    if len(scenario.dynamic_obstacles) and len(trace.times):
        track = scenario.dynamic_obstacles.positions_at(trace.times, include_maneuvers=True)
        tracks = {f"moving obstacle {k}": track[:, k] for k in range(track.shape[1])}
    written.append(save_figure(plot_paths_3d(scenario.terrain, scenario.flying_range, paths,
                                             static_obstacles=scenario.static_obstacles, dynamic_tracks=tracks,
                                             title=f"{scenario.name}: flown vs planned"), out / "paths_3d.png"))
    written.append(save_figure(plot_obstacles(scenario.flying_range, scenario.static_obstacles, tracks,
                                              scenario.dynamic_obstacles.radii.max(initial=0.0), paths=paths,
                                              terrain=scenario.terrain, title=f"{scenario.name}: top view"),
                               out / "paths_top.png"))
    formation = {f"UAV {i}": tuple(np.array(contents.formation[i]).T) for i in sorted(contents.formation)}
    written.append(save_figure(plot_time_series(formation, ylabel="formation error (m)",
                                                title="formation error |x_m - ref_m(t)|"),
                               out / "formation_error.png"))
    if graph is not None and len(trace.deviation_times):
        written.append(save_figure(plot_time_series(relative_series(trace, ids, *graph), ylabel="error (m)",
                                                    title="relative formation errors |(x_m - x_n) - r_mn(t)|"),
                                   out / "relative_formation_error.png"))
    if len(trace.times) and len(ids) > 1:
        separation = safety.uav_separations(trace.positions).min(axis=(1, 2))
        written.append(save_figure(plot_time_series({"min over UAV pairs": (trace.times, separation)},
                                                    ylabel="separation (m)", title="minimum inter-UAV separation",
                                                    threshold=scenario.safety.uav, threshold_label="d_safe"),
                                   out / "separation.png"))
    if len(trace.times):
        lowest = np.where(safety.near_endpoints(scenario, trace.positions), np.inf,
                          safety.terrain_clearance(scenario, trace.positions)).min(axis=1)
        written.append(save_figure(plot_time_series({"min over UAVs (outside take-off/landing zones)":
                                                     (trace.times, lowest)},
                                                    ylabel="terrain clearance (m)", title="minimum terrain clearance",
                                                    threshold=scenario.safety.terrain, threshold_label="limit"),
                                   out / "terrain_clearance.png"))
    histories: dict[str, dict[str, list[float]]] = {}
    for row in contents.progress:
        if row["plan_id"] == 0:
            history = histories.setdefault(f"UAV {row['uav_id']}", {"fitness": [], "f_tr": [], "f_co": [],
                                                                   "beta": []})
            history["fitness"].append(row["best_fitness"])
            history["f_tr"].append(row["terrain"])
            history["f_co"].append(row["collision"])
            history["beta"].append(row["beta"])
    if histories:
        written.append(save_figure(plot_convergence(histories, objectives=("fitness", "f_tr", "f_co"),
                                                    title="planner convergence (every progress sample)"),
                                   out / "convergence.png"))
        written.append(save_figure(plot_series({k: v["beta"] for k, v in histories.items()},
                                               ylabel="fractional order beta", title="FO-VPPSO beta (Eq. 45)"),
                                   out / "beta.png"))
    return written
