"""Matplotlib (Agg, no pyplot) figures of paths, obstacles and convergence, shared by the planning
campaign and the bag report.

Inputs are plain arrays (paths or flown trajectories (P, 3) in metres, histories per iteration)
plus the world model objects; axes are drawn in ``unit`` metres (km by default). Every function
returns a Figure; :func:`save_figure` writes it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from numpy.typing import NDArray

from world_sim.obstacles import StaticObstacles
from world_sim.terrain import GaussianTerrain

OBJECTIVE_LABELS = {
    "fitness": "fitness f_LE + f_TR + f_CO + penalty",
    "f_le": "flight length cost f_LE",
    "f_tr": "mountain terrain cost f_TR",
    "f_co": "collision cost f_CO",
    "constraint_penalty": "constraint penalty",
}


def _colours(count: int) -> list:
    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(count)]


def _label(key: object) -> str:
    return f"UAV {key}" if isinstance(key, int | np.integer) else str(key)


def terrain_grid(terrain: GaussianTerrain, flying_range: NDArray[np.float64], resolution: int = 80
                 ) -> tuple[NDArray, NDArray, NDArray]:
    """Terrain heights (m) on a resolution x resolution grid over the flying range: X, Y, Z."""
    x = np.linspace(flying_range[0, 0], flying_range[0, 1], resolution)
    y = np.linspace(flying_range[1, 0], flying_range[1, 1], resolution)
    grid_x, grid_y = np.meshgrid(x, y)
    return grid_x, grid_y, terrain.height(grid_x, grid_y)


def _cylinder_mesh(centre: NDArray, radius: float, bottom: float, top: float, unit: float
                   ) -> tuple[NDArray, NDArray, NDArray]:
    angle, height = np.meshgrid(np.linspace(0, 2 * np.pi, 30), np.array([bottom, top]))
    return ((centre[0] + radius * np.cos(angle)) / unit, (centre[1] + radius * np.sin(angle)) / unit,
            height / unit)


def plot_paths_3d(terrain: GaussianTerrain, flying_range: NDArray[np.float64],
                  paths: Mapping[object, NDArray[np.float64]], *,
                  static_obstacles: StaticObstacles | None = None,
                  dynamic_tracks: Mapping[str, NDArray[np.float64]] | None = None,
                  title: str = "", unit: float = 1000.0) -> Figure:
    """3-D paths over the terrain surface, with static cylinders and dynamic obstacle tracks (T, 2)."""
    fig = Figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    grid_x, grid_y, grid_z = terrain_grid(terrain, flying_range)
    ax.plot_surface(grid_x / unit, grid_y / unit, grid_z / unit, cmap="terrain", alpha=0.55, linewidth=0,
                    antialiased=False, rstride=2, cstride=2)
    if static_obstacles is not None:
        for centre, radius, height in zip(static_obstacles.centres, static_obstacles.radii,
                                          static_obstacles.heights, strict=True):
            ax.plot_surface(*_cylinder_mesh(centre, radius, 0.0, height, unit), color="red", alpha=0.35)
    for label, track in (dynamic_tracks or {}).items():
        ax.plot(track[:, 0] / unit, track[:, 1] / unit, np.zeros(len(track)), "--", color="blue", label=label)
    for colour, (key, path) in zip(_colours(len(paths)), paths.items(), strict=True):
        path = np.asarray(path)
        ax.plot(path[:, 0] / unit, path[:, 1] / unit, path[:, 2] / unit, color=colour, lw=1.8, label=_label(key))
        ax.scatter(*(path[0] / unit), color=colour, marker="o", s=15)
        ax.scatter(*(path[-1] / unit), color=colour, marker="*", s=40)
    ax.set_xlim(flying_range[0] / unit)
    ax.set_ylim(flying_range[1] / unit)
    ax.set_zlim(flying_range[2] / unit)
    suffix = " (km)" if unit == 1000.0 else f" ({unit:g} m)"
    ax.set_xlabel("x" + suffix)
    ax.set_ylabel("y" + suffix)
    ax.set_zlabel("z" + suffix)
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=7, ncols=2)
    return fig


def plot_projection(paths: Mapping[object, NDArray[np.float64]], plane: str, *,
                    terrain: GaussianTerrain | None = None, flying_range: NDArray[np.float64] | None = None,
                    title: str = "", unit: float = 1000.0) -> Figure:
    """Paths projected on the "xz" or "yz" plane; the terrain profile under each path if given."""
    if plane not in ("xz", "yz"):
        raise ValueError(f"plane must be 'xz' or 'yz', got {plane!r}")
    axis = 0 if plane == "xz" else 1
    fig = Figure(figsize=(9, 4.5))
    ax = fig.add_subplot()
    for colour, (key, path) in zip(_colours(len(paths)), paths.items(), strict=True):
        path = np.asarray(path)
        ax.plot(path[:, axis] / unit, path[:, 2] / unit, color=colour, lw=1.5, label=_label(key))
        if terrain is not None:
            dense = _densify(path)
            ax.plot(dense[:, axis] / unit, terrain.height(dense[:, 0], dense[:, 1]) / unit, ":", color=colour,
                    lw=0.8)
    if flying_range is not None:
        ax.set_xlim(flying_range[axis] / unit)
        ax.set_ylim(flying_range[2] / unit)
    suffix = " (km)" if unit == 1000.0 else f" ({unit:g} m)"
    ax.set_xlabel(plane[0] + suffix)
    ax.set_ylabel("z" + suffix)
    ax.set_title(title + ("; dotted: terrain under each path" if terrain is not None else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncols=3)
    return fig


def _densify(path: NDArray[np.float64], per_leg: int = 50) -> NDArray[np.float64]:
    fractions = np.linspace(0.0, 1.0, per_leg, endpoint=False)[:, None]
    legs = path[:-1, None] + fractions * (path[1:, None] - path[:-1, None])
    return np.concatenate([legs.reshape(-1, 3), path[-1:]])


def plot_convergence(histories: Mapping[object, Mapping[str, NDArray[np.float64]]], *,
                     objectives: Sequence[str] = ("fitness", "f_le", "f_tr", "f_co", "constraint_penalty"),
                     title: str = "") -> Figure:
    """Best value per iteration of each objective (one panel each), one line per UAV (paper Figs. 10/11)."""
    fig = Figure(figsize=(11, 2.6 * ((len(objectives) + 1) // 2)))
    axes = fig.subplots((len(objectives) + 1) // 2, 2, squeeze=False).ravel()
    colours = _colours(len(histories))
    for ax, objective in zip(axes, objectives, strict=False):
        for colour, (key, history) in zip(colours, histories.items(), strict=True):
            values = np.asarray(history[objective])
            ax.plot(np.arange(1, len(values) + 1), values, color=colour, lw=1.2, label=_label(key))
        ax.set_title(OBJECTIVE_LABELS.get(objective, objective), fontsize=9)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    for ax in axes[len(objectives):]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7, ncols=3)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_series(series: Mapping[str, NDArray[np.float64]], *, ylabel: str, title: str = "",
                logy: bool = False) -> Figure:
    """Lines per iteration (e.g. the β trace of each UAV, or mean swarm fitness per algorithm)."""
    fig = Figure(figsize=(8, 4))
    ax = fig.add_subplot()
    for colour, (label, values) in zip(_colours(len(series)), series.items(), strict=True):
        values = np.asarray(values)
        ax.plot(np.arange(1, len(values) + 1), values, color=colour, lw=1.2, label=_label(label))
    if logy:
        ax.set_yscale("log")
    _label_axes(ax, "iteration", ylabel, title, legend_columns=3)
    return fig


def plot_convergence_grid(panels: Mapping[str, Mapping[str, NDArray[np.float64]]], *, ylabel: str,
                          title: str = "", floor: float = 1e-12) -> Figure:
    """One log-scale panel per key (e.g. a benchmark function), one line per label (e.g. an algorithm).

    Values below ``floor`` (0 or negative, e.g. an exact optimum) are drawn at ``floor``.
    """
    columns = min(4, len(panels))
    rows = (len(panels) + columns - 1) // columns
    fig = Figure(figsize=(3.6 * columns, 2.8 * rows))
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax, (name, curves) in zip(axes, panels.items(), strict=False):
        for colour, (label, values) in zip(_colours(len(curves)), curves.items(), strict=True):
            values = np.maximum(np.asarray(values, dtype=float), floor)
            ax.plot(np.arange(1, len(values) + 1), values, color=colour, lw=1.2, label=label)
        ax.set_yscale("log")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("iteration", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{title} (values < {floor:g} drawn at {floor:g})")
    fig.tight_layout()
    return fig


def plot_band_series(groups: Mapping[str, Mapping[str, NDArray[np.float64]]], *, ylabel: str,
                     title: str = "") -> Figure:
    """One panel per group; per label the median over rows of a (trials, iterations) array and its IQR band."""
    fig = Figure(figsize=(6.5 * len(groups), 4.2))
    axes = fig.subplots(1, len(groups), squeeze=False).ravel()
    for ax, (group, series) in zip(axes, groups.items(), strict=True):
        cmap = colormaps["tab20"]
        for index, (label, rows) in enumerate(series.items()):
            rows = np.atleast_2d(np.asarray(rows, dtype=float))
            low, median, high = np.percentile(rows, [25, 50, 75], axis=0)
            steps = np.arange(1, rows.shape[1] + 1)
            ax.plot(steps, median, color=cmap(index % 20), lw=1.0, label=label)
            ax.fill_between(steps, low, high, color=cmap(index % 20), alpha=0.12, lw=0)
        _label_axes(ax, "iteration", ylabel, f"{title}: {group}", legend_columns=3)
    fig.tight_layout()
    return fig


def plot_time_series(series: Mapping[str, tuple[NDArray, NDArray]], *, ylabel: str, title: str,
                     threshold: float | None = None, threshold_label: str = "") -> Figure:
    """Lines of (times, values) per label against simulated time, with an optional limit line."""
    fig = Figure(figsize=(9, 4))
    ax = fig.add_subplot()
    for label, (times, values) in series.items():
        ax.plot(times, values, lw=1.0, label=label)
    if threshold is not None:
        ax.axhline(threshold, color="red", ls="--", lw=1.0, label=threshold_label)
    _label_axes(ax, "simulated time (s)", ylabel, title, legend_columns=4)
    return fig


def _label_axes(ax, xlabel: str, ylabel: str, title: str, legend_columns: int) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncols=legend_columns)


def plot_obstacles(flying_range: NDArray[np.float64], static_obstacles: StaticObstacles,
                   dynamic_tracks: Mapping[str, NDArray[np.float64]], dynamic_radius: float, *,
                   paths: Mapping[object, NDArray[np.float64]] | None = None,
                   terrain: GaussianTerrain | None = None, marks: int = 6, title: str = "",
                   unit: float = 1000.0) -> Figure:
    """Top view: static cylinders, dynamic obstacle tracks (T, 2) with its disc at a few instants, paths."""
    fig = Figure(figsize=(8, 7.5))
    ax = fig.add_subplot()
    if terrain is not None:
        grid_x, grid_y, grid_z = terrain_grid(terrain, flying_range)
        ax.contour(grid_x / unit, grid_y / unit, grid_z / unit, levels=8, colors="grey", linewidths=0.5)
    for centre, radius, height in zip(static_obstacles.centres, static_obstacles.radii, static_obstacles.heights,
                                      strict=True):
        ax.add_patch(_circle(centre / unit, radius / unit, "red", 0.3))
        ax.annotate(f"h = {height / unit:g}", centre / unit, ha="center", fontsize=7)
    styles = ["-", "--", ":", "-."]
    for style, (label, track) in zip(styles * len(dynamic_tracks), dynamic_tracks.items(), strict=False):
        track = np.asarray(track)
        ax.plot(track[:, 0] / unit, track[:, 1] / unit, style, color="blue", lw=1.2, label=label)
        for point in track[np.linspace(0, len(track) - 1, marks).astype(int)]:
            ax.add_patch(_circle(point / unit, dynamic_radius / unit, "blue", 0.08))
    for colour, (key, path) in zip(_colours(len(paths or {})), (paths or {}).items(), strict=True):
        path = np.asarray(path)
        ax.plot(path[:, 0] / unit, path[:, 1] / unit, color=colour, lw=1.2, label=_label(key))
    ax.set_xlim(flying_range[0] / unit)
    ax.set_ylim(flying_range[1] / unit)
    ax.set_aspect("equal")
    suffix = " (km)" if unit == 1000.0 else f" ({unit:g} m)"
    ax.set_xlabel("x" + suffix)
    ax.set_ylabel("y" + suffix)
    ax.set_title(title)
    ax.legend(fontsize=7, ncols=2, loc="upper left")
    return fig


def _circle(centre: NDArray, radius: float, colour: str, alpha: float) -> Circle:
    return Circle(tuple(centre), radius, color=colour, alpha=alpha)


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write a figure (PNG by the suffix) and return its path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path
