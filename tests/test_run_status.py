"""The live status line and warnings of a run (swarm_bringup.run_status), pure, with an injected clock."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_bringup.run_status import RunStatus, remaining_length
from world_sim.health import event_warning
from world_sim.scenario import load_scenario
from world_sim.uav_modes import MODE_ARRIVED, MODE_COLLIDED

SCENARIO = load_scenario("config/scenario1.yaml")


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_the_remaining_length_follows_the_path_from_its_nearest_point():
    path = np.array([[[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0], [1000.0, 2000.0, 0.0]]])
    assert remaining_length(np.array([[250.0, 30.0, 0.0]]), path) == pytest.approx(30.0 + 750.0 + 2000.0)
    assert remaining_length(np.array([[1000.0, 500.0, 40.0]]), path) == pytest.approx(40.0 + 1500.0)
    assert remaining_length(np.array([[1000.0, 2500.0, 0.0]]), path) == pytest.approx(500.0)  # past the goal


def test_the_status_line_shows_time_arrivals_speed_minima_formation_replans_and_eta():
    clock = Clock()
    status = RunStatus(SCENARIO, clock)
    ids = SCENARIO.uav_ids
    assert status.line().startswith("t=0.0 s | arrived 0/9 | speed -")
    middle = 0.5 * (SCENARIO.starts + SCENARIO.goals)
    middle[:, 2] = SCENARIO.terrain.height(middle[:, 0], middle[:, 1]) + 300.0
    status.add_plan(ids, [np.stack([start, goal]) for start, goal in zip(SCENARIO.starts, SCENARIO.goals,
                                                                         strict=True)])
    status.add_states(0.0, ids, SCENARIO.starts, np.zeros(9))
    clock.now += 10.0
    positions = middle.copy()
    positions[1] = positions[0] + [0.0, 400.0, 0.0]  # two UAVs 400 m apart
    positions[2, 2] -= 250.0  # one 50 m above the terrain
    modes = np.zeros(9)
    modes[3], modes[4] = MODE_ARRIVED, MODE_COLLIDED
    status.add_states(200.0, ids, positions, modes)
    for uav, error in zip(ids, [3.0, 4.0] + [np.nan] * 7, strict=True):
        status.add_formation(int(uav), error)
    status.add_plan([5], [np.stack([positions[5], SCENARIO.goals[5]])])  # a replan of UAV 5
    line = status.line()
    assert "t=200.0 s | arrived 1/9 (1 collided) | speed 20.0x" in line
    assert "min sep 400 m" in line and "min terrain 50 m" in line and "replans 1" in line
    assert f"formation {np.sqrt(12.5):.1f} m" in line
    active = [k for k in range(9) if k not in (3, 4)]
    left = remaining_length(positions[active], status.paths[active]).max()
    assert status.eta() == pytest.approx(left / SCENARIO.cruise_speed / 20.0) and line.endswith(
        f"ETA {status.eta():.0f} s")
    assert "\r" not in line and "\x1b" not in line
    status.add_states(201.0, ids, positions + np.array([0.0, 0.0, 500.0]), modes)
    assert "min sep 400 m" in status.line() and "min terrain 50 m" in status.line()  # minima over every state


def test_warnings_name_the_uav_the_limit_and_the_time():
    assert event_warning(88.5, 3, 2, 7, 480.0, 500.0) == \
        "t=88.5 s: UAV 2 below its separation with UAV 7: 480.0 m against 500 m, 20.0 m inside"
    assert event_warning(12.0, 0, 4, -1, 41.5, 50.0).startswith("t=12.0 s: UAV 4 below its terrain clearance: 41.5 m")
    assert event_warning(3.0, 4, 1, -1, 0.0, 150.0) is None  # a goal reached is no warning
    status = RunStatus(SCENARIO)
    assert status.add_safety(2, 0, float("nan")) is None
    assert status.add_safety(2, 3, 17.2) == ("t=17.2 s: UAV 2 safety filter fallback (3 new, 3 in all): no command "
                                             "kept every margin")
    assert status.add_safety(2, 3, 17.2) is None and status.add_safety(99, 5, 1.0) is None
