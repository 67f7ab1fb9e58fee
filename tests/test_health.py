"""/diagnostics' health statuses of the UAVs and the world (world_sim.health), on constructed states."""

from __future__ import annotations

import numpy as np

from world_sim.health import ERROR, OK, WARN, swarm_health
from world_sim.scenario import load_scenario
from world_sim.uav_modes import MODE_ARRIVED, MODE_COLLIDED, MODE_FLYING, MODE_HOLDING

SCENARIO = load_scenario("config/scenario1.yaml")  # 9 UAVs, d_safe 500 m, terrain clearance 50 m


def states() -> tuple[np.ndarray, np.ndarray]:
    middle = 0.5 * (SCENARIO.starts + SCENARIO.goals)
    middle[:, 2] = SCENARIO.terrain.height(middle[:, 0], middle[:, 1]) + 400.0
    return middle, np.full(9, MODE_FLYING)


def test_every_uav_and_the_world_report_ok_in_clear_flight():
    positions, modes = states()
    statuses = swarm_health(SCENARIO, list(SCENARIO.uav_ids), 120.0, positions, modes, {"separation": 0})
    assert [s.name for s in statuses] == [f"world_sim: uav{i}" for i in SCENARIO.uav_ids] + ["world_sim"]
    assert {s.level for s in statuses} == {OK} and statuses[0].message == "flying"
    values = dict(statuses[0].values)
    assert float(values["terrain clearance (m)"]) == 400.0 and values["mode"] == "flying"
    assert statuses[-1].message == "t=120.0 s, 0/9 arrived"


def test_a_breach_now_warns_a_collision_is_an_error_and_a_holding_uav_warns():
    positions, modes = states()
    positions[1] = positions[0] + [0.0, 420.0, 0.0]  # UAVs 0 and 1 420 m apart
    positions[2, 2] = SCENARIO.terrain.height(positions[2, 0], positions[2, 1]) + 30.0  # 30 m above the terrain
    modes[3], modes[4], modes[5] = MODE_COLLIDED, MODE_HOLDING, MODE_ARRIVED
    statuses = swarm_health(SCENARIO, list(SCENARIO.uav_ids), 88.0, positions, modes, {"separation": 1})
    by_uav = {s.hardware_id: s for s in statuses}
    assert by_uav["uav0"].level == WARN and by_uav["uav0"].message == "below separation"
    assert float(dict(by_uav["uav1"].values)["nearest UAV (m)"]) == 420.0
    assert by_uav["uav2"].level == WARN and by_uav["uav2"].message == "below terrain"
    assert by_uav["uav3"].level == ERROR and by_uav["uav3"].message == "collided"
    assert by_uav["uav4"].level == WARN and by_uav["uav4"].message == "holding"
    assert by_uav["uav5"].level == OK and by_uav["uav5"].message == "arrived"
    world = by_uav["world"]
    assert world.level == ERROR and world.message == "t=88.0 s, 1/9 arrived, 1 collided, 1 holding"
    assert ("breaches: separation", "1") in world.values
