"""The agent's safety filter (uav_agent.safety_filter) in closed loop with the world's fixed-wing model.

Adversarial nominal commands: each UAV pursues the other (or flies straight into the hazard); the
filter sees the other UAV only through a delayed, lossy link. Every encounter starts inside the
safe set (h >= 0) and must stay at or above the limit throughout.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_agent.agent_core import LinkSettings
from uav_agent.link_draws import DRAW_LOSS, message_uniform, message_uniforms
from uav_agent.safety_filter import Hazards, MovingObstacles, SafetyFilter, SafetySettings, Traffic, backup_positions
from uav_agent.traffic import TrafficPicture
from world_sim import safety
from world_sim.dynamics import FixedWingModel, FixedWingParams, G
from world_sim.scenario import parse_scenario
from world_sim.uav_modes import MODE_FLYING

PERIOD, STEP = 0.1, 0.05
MODEL = FixedWingModel(FixedWingParams(climb_min=-10.0, climb_max=10.0, cruise_speed=50.0))


def world(peaks=None, cylinders=(), uavs=2, size=40.0):
    """A scenario in km: flat (a negligible peak far away) unless ``peaks``; starts/goals far from the action."""
    data = {
        "name": "safety", "length_unit": "km",
        "flying_range": {"x": [0.0, size], "y": [0.0, size], "z": [0.0, 4.0]},
        "terrain": {"peaks": peaks or [{"height": 0.001, "centre": [0, 0], "sigma": [1, 1]}]},
        "uavs": [{"id": i, "role": "leader" if i == 0 else "follower", "start": [0.5 + i, 0.5, 0],
                  "goal": [size - 0.5 - i, 0.5, 1.0]} for i in range(uavs)],
        "static_obstacles": [{"position": list(c[:2]), "radius": c[2], "height": c[3]} for c in cylinders],
        "safety": {"obstacle_distance": 0.3, "uav_distance": 0.5, "terrain_clearance": 0.05,
                   "takeoff_radius": 0.2},
        "cost": {"terrain_q": 1.0, "terrain_penalty": 50.0, "collision_penalty": 100.0,
                 "constraint_penalty": 10.0, "samples_per_leg": 20},
        "constraints": {"leg_length": [0.1, 40.0], "max_turn_angle_deg": 60, "max_climb_angle_deg": 30,
                        "max_altitude": 3.5},
        "mission": {"cruise_speed": 0.05},
    }
    return parse_scenario(data)


def pursuit(position, velocity, target, speed=50.0, gain=0.5):
    """The adversarial nominal: turn at up to the full rate towards ``target``, hold ``speed`` and level off."""
    heading = math.atan2(velocity[1], velocity[0])
    bearing = math.atan2(target[1] - position[1], target[0] - position[0])
    error = (bearing - heading + math.pi) % (2 * math.pi) - math.pi
    lateral = float(np.clip(2.0 * error * np.linalg.norm(velocity[:2]), -G, G))
    along = velocity / max(np.linalg.norm(velocity), 1e-9)
    side = np.array([-math.sin(heading), math.cos(heading), 0.0])
    return gain * (speed - np.linalg.norm(velocity)) * along + lateral * side + np.array([0.0, 0.0, -0.5 * velocity[2]])


def initial_barrier(flt, position, velocity, other, other_velocity, cooperating):
    """h at the start against the other UAV: the filter's barrier of a zero command (inf: out of reach)."""
    traffic = Traffic(other[None], other_velocity[None], np.zeros(1), (1,), np.array([cooperating]))
    counts = flt.commands, flt.changes, flt.fallbacks
    barrier = flt.filter(position, velocity, np.zeros(3), traffic).barrier
    flt.commands, flt.changes, flt.fallbacks = counts
    return barrier


def fly_pair(start, velocities, *, delay=0.0, loss=0.0, seed=0, duration=60.0, scenario=None, intruder=False):
    """Two UAVs pursuing each other through the filter; the other's state arrives ``delay`` s late and is
    lost with probability ``loss``. ``intruder``: UAV 1 flies straight on without a filter (UAV 0 knows it
    as non-cooperating). Returns (min distance, filters, barrier at t = 0 per UAV)."""
    scenario = scenario or world()
    state = MODEL.initial_state(np.asarray(start, float), np.asarray(velocities, float))
    filters = [SafetyFilter(Hazards.of(scenario, i), MODEL, SafetySettings(), PERIOD, i) for i in (0, 1)]
    rng = np.random.default_rng(seed)
    history = []  # (t, positions, velocities)
    received = [None, None]  # per receiver: (t, position, velocity) of the other
    closest, initial = math.inf, None
    for k in range(int(duration / PERIOD)):
        now = k * PERIOD
        p, v = MODEL.positions(state), MODEL.velocities(state)
        history.append((now, p, v))
        arrived = [h for h in history if h[0] <= now - delay + 1e-9]
        commands = np.zeros((2, 3))
        for i in (0, 1):
            j = 1 - i
            if arrived and rng.random() >= loss:
                t_sent, ps, vs = arrived[-1]
                received[i] = (t_sent, ps[j], vs[j])
            traffic = Traffic.none() if received[i] is None else Traffic(
                received[i][1][None], received[i][2][None], np.array([now - received[i][0]]), (j,),
                np.array([not intruder]))
            if intruder and i == 1:
                continue  # straight on, deaf to the filter
            result = filters[i].filter(p[i], v[i], pursuit(p[i], v[i], p[j]), traffic)
            commands[i] = result.acceleration
        if initial is None:
            initial = [initial_barrier(f, p[i], v[i], p[1 - i], v[1 - i], not intruder) for i, f in enumerate(filters)]
            initial = initial[:1] if intruder else initial
        for _ in range(round(PERIOD / STEP)):
            state = MODEL.step(state, commands, STEP)
            closest = min(closest, float(np.linalg.norm(state[0, :3] - state[1, :3])))
    return closest, filters, initial


def test_backup_positions_are_the_closed_form_turn():
    """A full-rate circle from heading 0 returns to its start after 2π/ω, a quarter turn is offset by one radius."""
    speed, omega = 50.0, G / 50.0
    radius = speed / omega
    times = np.array([0.0, 0.5 * math.pi / omega, 2 * math.pi / omega])
    points = backup_positions(np.zeros((1, 3)), np.array([[speed, 0.0, 0.0]]), np.array([[omega]]),
                              np.array([[math.inf]]), np.array([0.0]), 1e6, 1e6, 1.0, times)[0, 0]
    np.testing.assert_allclose(points[1], [radius, radius, 0.0], atol=1e-6)
    np.testing.assert_allclose(points[2], [0.0, 0.0, 0.0], atol=1e-6)
    turn_then_straight = backup_positions(np.zeros((1, 3)), np.array([[speed, 0.0, 0.0]]), np.array([[-omega]]),
                                          np.array([[0.5 * math.pi / omega]]), np.array([0.0]), 100.0, 1e6, 1.0,
                                          np.array([0.5 * math.pi / omega + 10.0]))[0, 0, 0]
    np.testing.assert_allclose(turn_then_straight, [radius, -radius - 10 * speed, 0.0], atol=1e-6)


@pytest.mark.parametrize("name, start, velocities", [
    ("head-on", [[10000, 20000, 1000], [11600, 20000, 1000]], [[50, 0, 0], [-50, 0, 0]]),
    ("head-on, fast", [[10000, 20000, 1000], [12000, 20000, 1000]], [[60, 0, 0], [-60, 0, 0]]),
    ("crossing", [[10000, 20000, 1000], [11200, 18800, 1000]], [[50, 0, 0], [0, 50, 0]]),
    ("overtaking", [[10000, 20000, 1000], [11500, 20000, 1000]], [[60, 0, 0], [25, 0, 0]]),
])
@pytest.mark.parametrize("delay, loss", [(0.0, 0.0), pytest.param(0.5, 0.2, marks=pytest.mark.slow)])
def test_pairs_keep_the_separation(name, start, velocities, delay, loss):
    closest, _filters, initial = fly_pair(start, velocities, delay=delay, loss=loss)
    assert min(initial) >= 0, f"{name}: the encounter must start inside the safe set"
    assert closest >= 500.0, f"{name}: closest approach {closest:.0f} m"


@pytest.mark.parametrize("name, start, velocities", [
    ("head-on", [[10000, 20000, 1000], [12000, 20000, 1000]], [[50, 0, 0], [-50, 0, 0]]),
    ("crossing", [[10000, 20000, 1000], [11500, 18500, 1000]], [[50, 0, 0], [0, 50, 0]]),
])
def test_a_non_cooperating_intruder_is_avoided_alone(name, start, velocities):
    """UAV 1 holds its course deaf to everything (holding, or its agent gone): UAV 0's filter alone keeps apart."""
    closest, _, initial = fly_pair(start, velocities, intruder=True)
    assert initial[0] >= 0, f"{name}: the encounter must start inside the safe set"
    assert closest >= 500.0, f"{name}: closest approach {closest:.0f} m"


@settings(max_examples=8, deadline=None)
@given(angle=st.floats(0, 2 * math.pi), offset=st.floats(-300, 300), gap=st.floats(1500, 2500),
       speeds=st.tuples(st.floats(30, 60), st.floats(30, 60)), seed=st.integers(0, 100))
@pytest.mark.slow
def test_random_encounters_inside_the_safe_set_stay_safe(angle, offset, gap, speeds, seed):
    """Hypothesis: any encounter that starts inside the safe set keeps >= uav_distance (0.3 s delay, 20 % loss)."""
    other = np.array([10000 + gap, 20000 + offset, 1000.0])
    start = [[10000, 20000, 1000.0], other]
    velocities = [[speeds[0], 0, 0], [speeds[1] * math.cos(angle), speeds[1] * math.sin(angle), 0]]
    closest, _, initial = fly_pair(start, velocities, delay=0.3, loss=0.2, seed=seed, duration=50.0)
    if min(initial) < 0:
        return  # outside the documented safe set: no claim
    assert closest >= 500.0


def fly_alone(scenario, start, velocity, target, duration=120.0):
    """One UAV flying straight at ``target`` through the filter; the run's world_sim.safety minima."""
    state = MODEL.initial_state(np.asarray([start], float), np.asarray([velocity], float))
    flt = SafetyFilter(Hazards.of(scenario, 0), MODEL, SafetySettings(), PERIOD, 0)
    initial = flt.margins(state[:, :3], MODEL.velocities(state), Traffic.none(), MovingObstacles.none()) \
        .min(axis=2).max()
    terrain = obstacle = fence = math.inf
    for _ in range(int(duration / PERIOD)):
        p, v = MODEL.positions(state)[0], MODEL.velocities(state)[0]
        command = flt.filter(p, v, pursuit(p, v, target)).acceleration
        for _ in range(round(PERIOD / STEP)):
            state = MODEL.step(state, command[None], STEP)
            position = state[:, :3]
            terrain = min(terrain, float(safety.terrain_clearance(scenario, position)[0]))
            if len(scenario.static_obstacles):
                obstacle = min(obstacle, float(safety.static_clearance(scenario, position).min()))
            fence = min(fence, float(safety.geofence_margin(scenario, position)[0]))
    return initial, terrain, obstacle, fence, flt


@pytest.mark.parametrize("height, sigma", [(1.5, 0.6), (1.0, 1.243)])  # a wall (~57°) and a 26° slope
def test_terrain_ahead_is_cleared_by_climb_or_turn(height, sigma):
    scenario = world(peaks=[{"height": height, "centre": [20, 20], "sigma": [sigma, 30]}])
    initial, terrain, _, _, flt = fly_alone(scenario, [14000, 20000, 250], [50, 0, 0], [30000, 20000, 250])
    assert initial >= 0
    assert terrain >= 50.0
    assert flt.changes > 0


def test_cylinder_ahead_is_avoided():
    scenario = world(cylinders=[(20, 20, 2.0, 3.0)])
    initial, _, obstacle, _, flt = fly_alone(scenario, [14000, 20000, 1000], [50, 0, 0], [30000, 20000, 1000])
    assert initial >= 0
    assert obstacle >= 300.0
    assert flt.changes > 0


def test_geofence_corner_is_kept():
    scenario = world()
    initial, _, _, fence, flt = fly_alone(scenario, [36000, 36000, 1000], [35, 35, 0], [60000, 60000, 1000])
    assert initial >= 0
    assert fence >= 0.0
    assert flt.changes > 0


def test_nominal_passes_unchanged_when_nothing_is_near():
    flt = SafetyFilter(Hazards.of(world(), 0), MODEL, SafetySettings(), PERIOD, 0)
    nominal = np.array([0.3, -0.2, 0.1])
    result = flt.filter(np.array([20000.0, 20000.0, 1000.0]), np.array([50.0, 0.0, 0.0]), nominal)
    assert not result.changed and not result.fallback and result.barrier == math.inf
    np.testing.assert_array_equal(result.acceleration, nominal)
    near = flt.filter(np.array([20000.0, 1200.0, 1000.0]), np.array([50.0, 0.0, 0.0]), nominal)  # fence in reach
    assert math.isfinite(near.barrier) and not near.changed


def test_settings_are_checked():
    with pytest.raises(ValueError, match="traffic_step"):
        SafetySettings(traffic_step=0.0)
    with pytest.raises(ValueError, match="turn_angles"):
        SafetySettings(turn_angles=(0.0,))


def test_traffic_link_draws_are_the_consensus_draws():
    """The vectorized hash is agent_core.message_uniform: a state the consensus loses, the filter loses too."""
    senders = np.array([0, 3, 17, 199])
    for seed, receiver, stamp, draw in [(0, 1, 0.0, 0), (7, 12, 123.45, 1), (2**40, 0, 1e5 + 0.1, 0)]:
        expected = [message_uniform(seed, receiver, int(s), stamp, draw) for s in senders]
        np.testing.assert_array_equal(message_uniforms(seed, receiver, senders, stamp, draw), expected)


def test_traffic_picture_delays_drops_and_ages_states():
    link = LinkSettings(extra_delay=0.5, loss_probability=0.3)
    picture = TrafficPicture(1, link, seed=4, timeout=10.0)
    ids = np.arange(6)
    for k in range(11):
        stamp = 0.1 * k
        picture.receive(stamp, ids, np.full((6, 3), stamp), np.ones((6, 3)), np.where(ids == 5, 2, MODE_FLYING))
    known = picture.known(1.0)
    assert 1 not in known.ids and set(known.ids) <= {0, 2, 3, 4, 5}
    for uav, age, position in zip(known.ids, known.ages, known.positions, strict=True):
        stamps = [0.1 * k for k in range(11) if 0.1 * k <= 0.5 + 1e-9
                  and message_uniform(4, 1, uav, 0.1 * k, DRAW_LOSS) >= 0.3]
        assert age == pytest.approx(1.0 - stamps[-1]) and position[0] == pytest.approx(stamps[-1])
    assert list(known.cooperating) == [uav != 5 for uav in known.ids]  # UAV 5 is not flying: non-cooperating
    assert len(picture.known(20.0).ids) == 0  # nobody heard for longer than the timeout
