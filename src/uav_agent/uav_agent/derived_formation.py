"""A formation for any N-UAV scenario, derived from its starts and goals.

Graph: a chain through the UAVs in the lateral order of their starts, i.e. sorted by the
position across the mean start→goal heading (left to right), so that every UAV exchanges states
with the one or two UAVs beside it; a chain is connected with the fewest links. Slots
(``formation.offsets``, body frame forward/left/up) are the starts relative to the leader's
start. Gains, delay, leader-follower and simulation settings are those of a base formation file
(the configured ``formation.yaml``); the leader is the base file's leader when the scenario has
that id, else the scenario's first UAV. The delay margin of the derived graph is computed by the
caller (uav_agent.delay_margin), which refuses a configured delay at or above it.
"""

from __future__ import annotations

import copy
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import NDArray


def _mean_heading(starts: NDArray[np.float64], goals: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Unit vectors (2,) of the mean start→goal heading (+x if none) and of its left."""
    heading = np.mean(goals[:, :2] - starts[:, :2], axis=0)
    norm = np.linalg.norm(heading)
    heading = heading / norm if norm > 0 else np.array([1.0, 0.0])
    return heading, np.array([-heading[1], heading[0]])


def lateral_chain(starts: NDArray[np.float64], goals: NDArray[np.float64]) -> list[tuple[int, int]]:
    """Edges (row indices) of the chain through the starts in their lateral order."""
    _, left = _mean_heading(starts, goals)
    order = np.argsort(starts[:, :2] @ left, kind="stable")
    return [(int(a), int(b)) for a, b in pairwise(order)]


def body_offsets(starts: NDArray[np.float64], goals: NDArray[np.float64], leader: int) -> NDArray[np.float64]:
    """(n, 3) slots: each start relative to the leader's, as (forward, left, up) along the mean heading."""
    heading, left = _mean_heading(starts, goals)
    relative = starts - starts[leader]
    return np.column_stack([relative[:, :2] @ heading, relative[:, :2] @ left, relative[:, 2]])


def derived_formation(base: dict[str, Any], uav_ids: NDArray, starts: NDArray[np.float64],
                      goals: NDArray[np.float64]) -> dict[str, Any]:
    """The formation YAML document (as a dict) for these UAVs, with the base file's settings."""
    ids = [int(i) for i in uav_ids]
    if sorted(ids) != list(range(len(ids))):
        raise ValueError(f"UAV ids must be 0..{len(ids) - 1} to derive a formation, got {sorted(ids)}")
    document = copy.deepcopy(base)
    leader_follower = document.setdefault("leader_follower", {})
    leader = leader_follower.get("leader", 0)
    leader = leader if leader in ids else ids[0]
    leader_follower["leader"] = leader
    document["n_uav"] = len(ids)
    document["graph"] = {"directed": False,
                         "edges": [[ids[a], ids[b]] for a, b in lateral_chain(starts, goals)]}
    rows = np.argsort(ids)  # row of UAV id k
    offsets = body_offsets(starts[rows], goals[rows], leader)
    document.setdefault("formation", {})["offsets"] = [[round(float(v), 3) for v in row] for row in offsets]
    consensus = document.setdefault("consensus", {})
    if isinstance(consensus.get("h"), list):  # one value per UAV of the base file: not transferable
        consensus["h"] = 1.0
    return document
