"""The swarm's health as /diagnostics reports it (diagnostic_msgs levels), pure: one status per UAV and one
for the world.

Per UAV (name ``world_sim: uavN``, hardware id ``uavN``): ERROR when it collided; WARN when it is below
a limit *now* (terrain clearance outside the take-off and landing zones, separation from the nearest
UAV, obstacle clearance, the geofence: world_sim.safety's measures and the scenario's limits) or
holding (its agent silent or without a plan); else OK with its mode. Values: mode, the clearances
and the nearest UAV's distance. The world (``world_sim``): ERROR if a UAV collided, WARN if a limit
was breached so far or a UAV holds, else OK; values: simulated time, arrived, collided, breaches so
far per kind. ``rqt_robot_monitor``, Foxglove's diagnostics panel and ``ros2 topic echo`` read them.
:func:`event_warning` words a /world/events breach as the world logs it and ``swarm run`` prints it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from world_sim import safety
from world_sim.scenario import Scenario
from world_sim.uav_modes import MODE_ARRIVED, MODE_COLLIDED, MODE_HOLDING, UavMode

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels

EVENT_KINDS = ("terrain", "obstacle", "moving obstacle", "separation", "goal reached", "plan infeasible",
               "plan refused", "geofence")  # swarm_msgs/SwarmEvent KIND_* by value (tests/test_msgs_roundtrip.py)
LIMIT_EVENTS = {0: "terrain clearance", 1: "obstacle clearance", 2: "moving-obstacle clearance",
                3: "separation", 7: "geofence margin"}  # swarm_msgs/SwarmEvent kinds with a limit


def event_warning(stamp: float, kind: int, uav_id: int, other_id: int, distance: float, threshold: float) -> str | None:
    """The warning line of a /world/events event (None: not a warning, e.g. a goal reached or a plan event)."""
    name = LIMIT_EVENTS.get(kind)
    if name is None:
        return None
    other = f" with UAV {other_id}" if kind == 3 else f" (obstacle {other_id})" if kind in (1, 2) else ""
    depth = "" if kind == 7 else f", {threshold - distance:.1f} m inside"
    return f"t={stamp:.1f} s: UAV {uav_id} below its {name}{other}: {distance:.1f} m against {threshold:g} m{depth}"


@dataclass(frozen=True)
class Health:
    """One DiagnosticStatus: name, hardware id, level, message and key-value pairs."""

    name: str
    hardware_id: str
    level: int
    message: str
    values: tuple[tuple[str, str], ...]


def _metres(value: float) -> str:
    return "none" if not np.isfinite(value) else f"{value:.1f}"


def swarm_health(scenario: Scenario, ids: Sequence[int], time: float, positions: NDArray[np.float64],
                 modes: NDArray, breaches: Mapping[str, int]) -> list[Health]:
    """The statuses of every UAV (positions (N, 3), modes (N,)) and of the world (module docstring);
    ``breaches``: limit name -> count of breaches so far."""
    limits = scenario.safety
    n = len(ids)
    terrain = np.where(safety.near_endpoints(scenario, positions), np.inf, safety.terrain_clearance(scenario,
                                                                                                    positions))
    gaps = safety.uav_separations(positions) if n > 1 else np.full((n, n), np.inf)
    nearest = np.where(np.eye(n, dtype=bool), np.inf, gaps).min(axis=1, initial=np.inf)
    obstacle = np.full(n, np.inf)
    if len(scenario.static_obstacles):
        obstacle = np.minimum(obstacle, safety.static_clearance(scenario, positions).min(axis=1))
    if len(scenario.dynamic_obstacles):
        obstacle = np.minimum(obstacle, safety.dynamic_clearance(scenario, positions, time).min(axis=1))
    fence = safety.geofence_margin(scenario, positions)
    done = (modes == MODE_ARRIVED) | (modes == MODE_COLLIDED)
    below = {"terrain": terrain < limits.terrain, "separation": nearest < limits.uav,
             "obstacle": obstacle < limits.obstacle, "geofence": fence < 0.0}
    statuses = []
    for row, uav_id in enumerate(ids):  # one status message per UAV: the message is the output, built per row
        mode = UavMode(int(modes[row])).name.lower()
        breached = [name for name, mask in below.items() if mask[row] and not done[row]]
        level = ERROR if modes[row] == MODE_COLLIDED else WARN if breached or modes[row] == MODE_HOLDING else OK
        message = "collided" if level == ERROR else ("below " + ", ".join(breached)) if breached else mode
        statuses.append(Health(f"world_sim: uav{uav_id}", f"uav{uav_id}", level, message, (
            ("mode", mode), ("terrain clearance (m)", _metres(terrain[row])),
            ("nearest UAV (m)", _metres(nearest[row])), ("obstacle clearance (m)", _metres(obstacle[row])),
            ("geofence margin (m)", _metres(fence[row])))))
    collided, arrived = int((modes == MODE_COLLIDED).sum()), int((modes == MODE_ARRIVED).sum())
    holding = int((modes == MODE_HOLDING).sum())
    level = ERROR if collided else WARN if holding or any(breaches.values()) else OK
    message = f"t={time:.1f} s, {arrived}/{n} arrived" + (f", {collided} collided" if collided else "") \
        + (f", {holding} holding" if holding else "")
    statuses.append(Health("world_sim", "world", level, message, (
        ("simulated time (s)", f"{time:.2f}"), ("arrived", str(arrived)), ("collided", str(collided)),
        ("holding", str(holding)), *((f"breaches: {name}", str(count)) for name, count in breaches.items()))))
    return statuses
