"""Virtual leader, slot references, per-UAV timed paths and the leader–follower loop."""

import numpy as np
import pytest

from uav_agent.formation_controller import FormationGains, agent_formation_accel, formation_accel, slot_errors
from uav_agent.graph import chain_graph
from uav_agent.leader_follower import TABLE3_OFFSETS, OffsetFormation, PathFormation, VirtualLeader, slot_references
from world_sim.dynamics import make_model
from world_sim.timed_path import Reference, TimedPath

SQUARE = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0], [1000.0, 1000.0, 0.0], [0.0, 1000.0, 100.0]])
CHAIN = chain_graph([8, 6, 4, 2, 0, 1, 3, 5, 7])
GAINS = FormationGains(kp=0.02, kd=0.3, k1=0.01, k2=0.1)  # config/formation.yaml


def _on_polyline(w, s):
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(w, axis=0), axis=1))]
    return np.column_stack([np.interp(s, cum, w[:, k]) for k in range(3)])


def test_constant_speed_along_polyline_and_switching():
    vl = VirtualLeader(SQUARE, speed=40.0, t0=5.0)
    length = 2000.0 + np.hypot(1000.0, 100.0)
    assert vl.length == pytest.approx(length)
    t = 5.0 + np.linspace(0.0, length / 40.0, 500)
    ref = vl.reference(t)
    np.testing.assert_allclose(ref.position, _on_polyline(SQUARE, 40.0 * (t - 5.0)), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(ref.velocity, axis=1), 40.0)
    np.testing.assert_allclose(ref.acceleration, 0.0)
    # waypoint switching at the waypoints (25 s and 50 s after t0)
    idx = vl.reference(np.array([5.0, 29.9, 30.1, 54.9, 55.1])).waypoint_index
    assert idx.tolist() == [1, 1, 2, 2, 3]
    end = vl.reference(5.0 + length / 40.0 + 10.0)
    assert end.finished and end.waypoint_index == 3
    np.testing.assert_allclose(end.velocity, 40.0 * (SQUARE[3] - SQUARE[2]) / np.hypot(1000.0, 100.0))
    assert vl.reference(5.0 + length / 40.0 + 10.0).heading == pytest.approx(np.pi, abs=1e-12)


def test_fillets_are_c1_with_constant_speed():
    r = 200.0
    vl = VirtualLeader(SQUARE[:3], speed=40.0, turn_radius=r)
    assert vl.length == pytest.approx(2000.0 - 2 * r + r * np.pi / 2)
    dt = 0.05
    ref = vl.reference(np.arange(0.0, vl.length / 40.0, dt))
    np.testing.assert_allclose(np.linalg.norm(ref.velocity, axis=1), 40.0, atol=1e-9)
    jumps = np.linalg.norm(np.diff(ref.velocity, axis=0), axis=1)
    assert jumps.max() <= 40.0**2 / r * dt * 1.001  # continuous velocity, bounded acceleration
    acc = np.linalg.norm(ref.acceleration, axis=1)
    assert acc.max() == pytest.approx(40.0**2 / r)
    assert np.min(np.linalg.norm(ref.position - SQUARE[1], axis=1)) == pytest.approx(r * (np.sqrt(2) - 1), rel=1e-3)
    # switching at the fillet entry, R tan(45°) = R before the corner
    switch = vl.reference(np.array([(1000.0 - r) / 40.0 - 0.01, (1000.0 - r) / 40.0 + 0.01])).waypoint_index
    assert switch.tolist() == [1, 2]
    ref_hr = vl.reference(np.array([(1000.0 - r) / 40.0 + 1.0]))
    assert ref_hr.heading_rate[0] == pytest.approx(40.0 / r)


def test_fillet_radius_limited_by_short_legs():
    vl = VirtualLeader([[0, 0, 0], [100, 0, 0], [100, 100, 0]], speed=10.0, turn_radius=1e6)
    # tangent length ≤ half the shorter leg: radius 50 m for a right angle
    assert vl.length == pytest.approx(100.0 + 50.0 * np.pi / 2)


def test_u_turn_waypoint_keeps_reference_finite():
    vl = VirtualLeader([[0, 0, 0], [100, 0, 0], [0, 0, 0]], speed=10.0, turn_radius=50.0)
    ref = vl.reference(np.linspace(0.0, 20.0, 41))
    assert np.all(np.isfinite(ref.position)) and vl.length == pytest.approx(200.0)


def test_replace_path_is_continuous():
    vl = VirtualLeader(SQUARE[:2], speed=40.0)
    before = vl.reference(10.0).position.copy()
    new = np.array([[0.0, 500.0, 0.0], [3000.0, 500.0, 0.0], [3000.0, 3000.0, 0.0]])
    vl.replace_path(new, t=10.0)
    np.testing.assert_allclose(vl.reference(10.0).position, before, atol=1e-9)
    # it first heads to the nearest point of the new path (400, 500, 0), then flies along it
    np.testing.assert_allclose(vl.reference(10.0 + 500.0 / 40.0).position, [400.0, 500.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(vl.reference(10.0 + 1000.0 / 40.0).position, [900.0, 500.0, 0.0], atol=1e-9)
    assert vl.length == pytest.approx(500.0 + 2600.0 + 2500.0)
    # explicit current position (e.g. the actual UAV) and a path that is already behind it
    vl.replace_path(new[:2], np.array([3000.0, 500.0, 0.0]), t=20.0)
    ref = vl.reference(21.0)
    np.testing.assert_allclose(ref.position, [3040.0, 500.0, 0.0])
    with pytest.raises(ValueError, match="new_waypoints"):
        vl.replace_path(np.zeros((1, 3)), t=0.0)


def test_table3_line_abreast_slots_rotate_with_heading():
    assert TABLE3_OFFSETS.shape == (9, 3)
    starts_y = np.array([10, 12, 8, 14, 6, 16, 4, 18, 2]) * 1000.0  # Table 3 start points, heading +x
    east = Reference(np.array([0.0, 10000.0, 0.0]), np.array([40.0, 0.0, 0.0]), np.zeros(3))
    np.testing.assert_allclose(slot_references(east, TABLE3_OFFSETS).position[:, 1], starts_y)
    north = Reference(np.zeros(3), np.array([0.0, 40.0, 0.0]), np.zeros(3))
    np.testing.assert_allclose(slot_references(north, TABLE3_OFFSETS).position[1], [-2000.0, 0.0, 0.0], atol=1e-9)


def test_slot_derivatives_match_finite_differences_on_an_arc():
    vl = VirtualLeader([[0, 0, 0], [60000, 0, 0], [60000, 60000, 0]], speed=40.0, turn_radius=30000.0)
    form = OffsetFormation(vl)
    t = np.array([1000.0, 1100.0])  # on the arc (entry at 750 s, exit at ≈ 1928 s)
    h = 0.5
    ref = form.reference(t)
    vel_fd = (form.reference(t + h).position - form.reference(t - h).position) / (2 * h)
    acc_fd = (form.reference(t + h).velocity - form.reference(t - h).velocity) / (2 * h)
    np.testing.assert_allclose(ref.velocity, vel_fd, atol=1e-5)
    np.testing.assert_allclose(ref.acceleration, acc_fd, atol=1e-6)
    speeds = np.linalg.norm(ref.velocity[0], axis=1)
    np.testing.assert_allclose(speeds[[7, 8]], [40.0 * (1 - 8 / 30), 40.0 * (1 + 8 / 30)])  # inner/outer


def test_timed_path_with_and_without_blends():
    w = np.array([[0.0, 0.0, 0.0], [400.0, 0.0, 0.0], [400.0, 400.0, 0.0]])
    sharp = TimedPath.from_waypoints(w, 40.0, start_time=2.0)
    np.testing.assert_allclose(sharp.times, [2.0, 12.0, 22.0])
    np.testing.assert_allclose(sharp.reference(np.array([2.0, 12.0, 22.0])).position, w)
    smooth = TimedPath(w, sharp.times, blend_time=4.0)
    t = np.arange(2.0, 22.0, 0.01)
    ref = smooth.reference(t)
    assert np.linalg.norm(np.diff(ref.velocity, axis=0), axis=1).max() < 0.2  # C¹ (|a| = 40√2/4 ≈ 14 m/s²)
    np.testing.assert_allclose(smooth.reference(12.0).position, [400.0 - 20.0, 20.0, 0.0])  # cuts the corner
    np.testing.assert_allclose(smooth.reference(12.0).acceleration, [-10.0, 10.0, 0.0])
    np.testing.assert_allclose(smooth.reference(5.0).position, sharp.reference(5.0).position)
    np.testing.assert_allclose(smooth.reference(30.0).position, [400.0, 720.0, 0.0])  # extrapolates
    assert not TimedPath(w[:2], [0.0, 0.0]).flyable  # the planner's view of a UAV waiting: a position, no reference
    np.testing.assert_array_equal(TimedPath(w[:2], [0.0, 0.0]).position_at(1.0), w[1])
    with pytest.raises(ValueError, match="strictly increasing"):
        TimedPath(w[:2], [0.0, 0.0]).reference(0.0)
    with pytest.raises(ValueError, match="non-decreasing"):
        TimedPath(w[:2], [1.0, 0.0])


def test_path_formation_time_varying_offsets_and_replan_continuity():
    paths = [TimedPath.from_waypoints([[0, y, 0], [4000, y / 2, 0]], 40.0) for y in (0.0, 2000.0, -2000.0)]
    pf = PathFormation(paths)
    r0, r1 = pf.reference(0.0), pf.reference(50.0)
    assert r0.position.shape == (3, 3) and pf.reference(np.array([0.0, 1.0])).position.shape == (2, 3, 3)
    offset = lambda ref: ref.position[1] - ref.position[0]  # noqa: E731
    assert offset(r0)[1] > offset(r1)[1]  # the formation contracts: r_10(t) varies
    before = pf.reference(30.0)
    pf.replace_paths([TimedPath.from_waypoints([[0, y, 0], [9000, 3 * y, 0]], 40.0) for y in (0.0, 1.0, 2.0)], 30.0)
    np.testing.assert_allclose(pf.reference(30.0).position, before.position, atol=1e-9)
    with pytest.raises(ValueError, match="expected 3"):
        pf.replace_paths(paths[:2], 40.0)


def test_controller_equilibrium_and_agent_form():
    vl = VirtualLeader([[0, 0, 1000], [60000, 0, 1000], [60000, 60000, 1000]], 40.0, turn_radius=30000.0)
    form = OffsetFormation(vl)
    ref = form.reference(1000.0)
    u = formation_accel(ref.position, ref.velocity, ref, CHAIN.adjacency, GAINS)
    np.testing.assert_allclose(u, ref.acceleration, atol=1e-12)  # on the slots: pure feed-forward
    rng = np.random.default_rng(2)
    x = ref.position + rng.normal(0, 30, (9, 3))
    v = ref.velocity + rng.normal(0, 2, (9, 3))
    refd = form.reference(999.8)
    xd, vd = x - 0.2 * v, v.copy()
    u = formation_accel(x, v, ref, CHAIN.adjacency, GAINS, xd, vd, refd)
    for m in (0, 1, 7):
        nb = [] if m == 0 else CHAIN.neighbours(m).tolist()  # the leader ignores the coupling
        p, pv = refd.position, refd.velocity
        one = agent_formation_accel(
            x[m],
            v[m],
            Reference(ref.position[m], ref.velocity[m], ref.acceleration[m]),
            xd[m],
            vd[m],
            xd[nb],
            vd[nb],
            CHAIN.adjacency[m, nb],
            p[m] - p[nb],
            pv[m] - pv[nb],
            GAINS,
        )
        np.testing.assert_allclose(one, u[m], atol=1e-12)


def _fly(refs, dt, tau, gains=GAINS):
    """Fixed-wing closed loop on precomputed slot references (T, n, 3) with delayed coupling."""
    model = make_model("fixed_wing")
    lag = round(tau / dt)
    state = model.initial_state(refs.position[0], refs.velocity[0])
    steps, n = refs.position.shape[:2]
    xs, vs = np.empty((steps, n, 3)), np.empty((steps, n, 3))
    errs = np.empty((steps, n))
    for k in range(steps):
        xs[k], vs[k] = model.positions(state), model.velocities(state)
        j = max(k - lag, 0)
        ref = Reference(refs.position[k], refs.velocity[k], refs.acceleration[k])
        refd = Reference(refs.position[j], refs.velocity[j], refs.acceleration[j])
        u = formation_accel(xs[k], vs[k], ref, CHAIN.adjacency, gains, xs[j], vs[j], refd)
        errs[k] = slot_errors(xs[k], ref)
        state = model.step(state, u, dt)
    return errs


def test_fixed_wing_line_abreast_keeps_formation_on_curved_path():
    """9 fixed-wing UAVs, Table 3 line abreast (16 km wide), S-curve of 30 km radius with a 200 m climb.

    Bound: every slot error stays below 80 m (measured ≈ 54 m: the inner UAVs must brake from 40 to
    29 m/s at the fillet entry with thrust ≥ 0, i.e. drag-only deceleration) and is below 5 m again
    60 s after the second turn; with τ = 0.2 s of coupling delay.
    """
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    p0 = np.array([0.0, 0.0, 1000.0])
    p1 = p0 + np.array([18000.0, 0.0, 0.0])
    p2 = p1 + np.array([18000.0 * c, 18000.0 * s, 200.0])
    p3 = p2 + np.array([18000.0, 0.0, 0.0])
    leader = VirtualLeader(np.array([p0, p1, p2, p3]), 40.0, turn_radius=30000.0)
    dt = 0.1
    t = np.arange(8000.0 / 40.0, leader.length / 40.0, dt)
    errs = _fly(OffsetFormation(leader).reference(t), dt, 0.2)
    assert errs.max() < 80.0
    t_exit = (leader.length - (18000.0 - 30000.0 * np.tan(np.pi / 12))) / 40.0  # end of the second turn
    late = t > t_exit + 60.0
    assert late.sum() > 1000 and errs[late].max() < 5.0


def test_fixed_wing_per_uav_paths_time_varying_offsets():
    """Per-UAV planned paths (the runtime mode): the line abreast contracts from 2 km to 1 km spacing.

    Bound: slot error < 1 m throughout (measured ≈ 0.15 m: blended, feasible references).
    """
    paths = [
        TimedPath.from_waypoints(
            [[0, y, 1000], [12000, y, 1000], [24000, y / 2, 1100], [36000, y / 2, 1100]], 40.0, blend_time=20.0
        )
        for y in TABLE3_OFFSETS[:, 1]
    ]
    dt = 0.1
    t = np.arange(0.0, 800.0, dt)
    errs = _fly(PathFormation(paths).reference(t), dt, 0.2)
    assert errs.max() < 1.0
