"""Eq. (14) protocol, state history and the Eq. (16) delayed closed loop."""

import numpy as np
import pytest

from uav_agent.consensus import (
    ConsensusGains,
    NeighbourHistories,
    StateHistory,
    agent_consensus_accel,
    consensus_accel,
    formation_error,
    offsets_from_slots,
    simulate_closed_loop,
    velocity_disagreement,
)
from uav_agent.delay_margin import delay_margin
from uav_agent.graph import chain_graph

GAINS = ConsensusGains(k1=0.1, k2=0.4, k3=0.2)  # config/formation.yaml
CHAIN = chain_graph([8, 6, 4, 2, 0, 1, 3, 5, 7])


# --- StateHistory ------------------------------------------------------------------------------


def test_history_interpolates_linear_motion_exactly():
    h = StateHistory(capacity=8, dim=3)
    v = np.array([1.0, -2.0, 0.5])
    for t in (0.0, 0.1, 0.25, 0.4):
        h.add(t, v * t, v + t)  # velocity field varies linearly too
    x, vel = h.query(0.33)
    np.testing.assert_allclose(x, v * 0.33)
    np.testing.assert_allclose(vel, v + 0.33)
    np.testing.assert_allclose(h.query(0.1)[0], v * 0.1)
    assert h.query(-0.01) is None  # before the first sample
    assert h.query(0.41) is None  # after the last, no extrapolation allowed


def test_history_out_of_order_and_duplicates():
    h = StateHistory(capacity=8, dim=1)
    for t in (0.3, 0.1, 0.2, 0.0):
        h.add(t, [10 * t], [0.0])
    assert len(h) == 4 and h.t_first == 0.0 and h.t_last == 0.3
    np.testing.assert_allclose(h.query(0.15)[0], [1.5])
    h.add(0.2, [5.0], [0.0])  # same stamp replaces
    assert len(h) == 4
    np.testing.assert_allclose(h.query(0.2)[0], [5.0])


def test_history_bounded_memory_drops_oldest():
    h = StateHistory(capacity=4, dim=1)
    for t in range(10):
        assert h.add(float(t), [t], [1.0])
    assert len(h) == 4 and h.t_first == 6.0 and h.t_last == 9.0
    assert not h.add(1.0, [1.0], [1.0])  # older than everything in a full buffer: rejected
    assert h.add(6.5, [6.5], [1.0])  # in between: accepted, oldest dropped
    assert h.t_first == 6.5 and len(h) == 4
    assert h.query(6.2) is None


def test_history_matches_a_sorted_list_model_over_long_random_streams():
    """In order, out of order, repeated stamps, a full buffer for long: the newest ``capacity``
    samples in time order, as a plain sorted list keeps them (the buffer's window moves)."""
    rng = np.random.default_rng(7)
    for capacity in (2, 3, 8):
        h, model, t = StateHistory(capacity=capacity, dim=1), [], 0.0
        for _ in range(400):
            t += rng.uniform(0.1, 1.0)
            stamp = t if rng.random() < 0.7 else float(rng.choice([s for s, _ in model] or [t]) - rng.integers(0, 2))
            value = float(rng.normal())
            stamps = [s for s, _ in model]
            if stamp in stamps:
                model[stamps.index(stamp)] = (stamp, value)
                expected = True
            elif len(model) == capacity and stamp < stamps[0]:
                expected = False
            else:
                model = sorted([*model, (stamp, value)])[-capacity:]
                expected = True
            assert h.add(stamp, [value], [0.0]) == expected
            assert len(h) == len(model) and (h.t_first, h.t_last) == (model[0][0], model[-1][0])
            for stored_stamp, stored_value in model:
                assert h.query(stored_stamp)[0][0] == stored_value


def test_history_extrapolation_window_and_validation():
    h = StateHistory(capacity=4, dim=2, max_extrapolation=0.5)
    h.add(1.0, [0.0, 0.0], [2.0, 1.0])
    np.testing.assert_allclose(h.query(1.25)[0], [0.5, 0.25])
    np.testing.assert_allclose(h.query(1.25)[1], [2.0, 1.0])
    assert h.query(1.6) is None
    with pytest.raises(ValueError, match="finite"):
        h.add(2.0, [np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="2 components"):
        h.add(2.0, [0.0, 0.0, 0.0], [0.0, 0.0])
    h.clear()
    assert h.query(1.0) is None and h.t_last is None


def test_neighbour_histories_returns_available_subset():
    nb = NeighbourHistories([1, 3, 5], dim=3)
    nb.add(1, 0.0, [0, 0, 0], [1, 0, 0])
    nb.add(1, 1.0, [1, 0, 0], [1, 0, 0])
    nb.add(5, 0.8, [9, 9, 9], [0, 0, 0])  # starts after the query time
    ids, xs, vs = nb.delayed_states(0.5)
    assert ids.tolist() == [1]
    np.testing.assert_allclose(xs, [[0.5, 0, 0]])
    assert vs.shape == (1, 3)
    assert 3 in nb and 2 not in nb
    with pytest.raises(KeyError, match="not a neighbour"):
        nb.add(2, 0.0, [0, 0, 0], [0, 0, 0])
    ids, xs, _ = NeighbourHistories([4]).delayed_states(0.0)
    assert ids.size == 0 and xs.shape == (0, 3)


# --- Eq. (14) ----------------------------------------------------------------------------------


def _hand_case():
    a = np.array([[0.0, 1.0, 2.0], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0]])
    xd = np.array([[0.0, 0.0], [3.0, 1.0], [-1.0, 2.0]])
    vd = np.array([[1.0, 0.0], [2.0, 1.0], [0.0, -1.0]])
    v = np.array([[1.5, 0.0], [2.0, 2.0], [0.0, 0.0]])
    r = np.zeros((3, 3, 2))
    r[0, 1], r[0, 2], r[1, 0] = (-2.0, 0.0), (1.0, -1.0), (2.0, 0.0)
    return a, xd, vd, v, r


def test_eq14_single_step_hand_computation():
    a, xd, vd, v, r = _hand_case()
    gains = ConsensusGains(0.5, 0.2, 0.1)
    u = consensus_accel(xd, vd, v, a, gains, np.array([1.0, 0.0, 1.0]), np.array([10.0, 0.0]), r)
    # agent 0: 1·[0.5(1,1) + 0.2(1,1)] + 2·[0.5(0,1) + 0.2(−1,−1)] + 0.1(8.5, 0)
    # agent 1: 0.5·[0.5(−1,−1) + 0.2(−1,−1)], h = 0; agent 2: no neighbours, 0.1(10, 0)
    np.testing.assert_allclose(u, [[1.15, 1.3], [-0.35, -0.35], [1.0, 0.0]])


def test_agent_function_matches_vectorised_row_with_heard_subset():
    a, xd, vd, v, r = _hand_case()
    gains = ConsensusGains(0.5, 0.2, 0.1)
    heard = [2]  # agent 0 has not heard agent 1: its edge drops out
    mask = np.array([[0, 0, 1], [1, 1, 1], [1, 1, 1]], dtype=float)
    full = consensus_accel(xd, vd, v, a * mask, gains, 1.0, np.array([10.0, 0.0]), r)
    one = agent_consensus_accel(
        xd[0], vd[0], v[0], xd[heard], vd[heard], a[0, heard], r[0, heard], gains, 1.0, np.array([10.0, 0.0])
    )
    np.testing.assert_allclose(one, full[0])
    alone = agent_consensus_accel(
        xd[0], vd[0], v[0], np.empty((0, 2)), np.empty((0, 2)), [], np.empty((0, 2)), gains, 1.0, np.array([10.0, 0.0])
    )
    np.testing.assert_allclose(alone, 0.1 * (np.array([10.0, 0.0]) - v[0]))


def test_offset_sign_convention_equilibrium():
    """x_m − x_n = r_mn (Eq. 17) with v = v_s is an equilibrium of Eq. (14)."""
    rng = np.random.default_rng(1)
    slots = rng.normal(0, 1000, (9, 3))
    r = offsets_from_slots(slots)
    np.testing.assert_allclose(r[2, 5], slots[2] - slots[5])
    x = slots + np.array([50.0, -20.0, 3.0])  # any common translation
    vs = np.array([40.0, 0.0, 0.0])
    v = np.tile(vs, (9, 1))
    u = consensus_accel(x, v, v, CHAIN.adjacency, GAINS, 1.0, vs, r)
    np.testing.assert_allclose(u, 0.0, atol=1e-9)
    assert formation_error(x, r) < 1e-9
    # flipping the sign of r is NOT an equilibrium
    assert np.abs(consensus_accel(x, v, v, CHAIN.adjacency, GAINS, 1.0, vs, -r)).max() > 1.0


def test_time_varying_offsets_rate_term():
    """Slots moving apart: with ṙ_mn in the coupling the exact slot motion is an equilibrium."""
    slots = np.array([[0.0, 0.0], [0.0, 100.0], [0.0, -100.0]])
    rates = np.array([[5.0, 0.0], [5.0, 2.0], [5.0, -2.0]])  # per-agent reference velocities ṗ_m
    a = np.array([[0, 1, 1], [1, 0, 0], [1, 0, 0]], dtype=float)
    u = consensus_accel(slots, rates, rates, a, GAINS, 1.0, rates, offsets_from_slots(slots), offsets_from_slots(rates))
    np.testing.assert_allclose(u, 0.0, atol=1e-12)
    u_const = consensus_accel(slots, rates, rates, a, GAINS, 1.0, rates, offsets_from_slots(slots))
    assert np.abs(u_const).max() > 0.1  # without ṙ the velocity coupling fights the formation change


# --- Eq. (16) closed loop ------------------------------------------------------------------------


def _initial(seed=0, d=2):
    rng = np.random.default_rng(seed)
    slots = np.column_stack([np.zeros(9), np.array([0, 2, -2, 4, -4, 6, -6, 8, -8]) * 1000.0])[:, :d]
    vs = np.array([40.0, 0.0])[:d]
    x0 = slots + rng.normal(0, 100, slots.shape)
    v0 = vs + rng.normal(0, 5, slots.shape)
    return slots, vs, x0, v0


def test_matrix_form_matches_protocol():
    slots, vs, x0, v0 = _initial()
    r = offsets_from_slots(slots)
    tau, dt = 1e-3, 1e-5
    res = simulate_closed_loop(CHAIN.adjacency, GAINS, 1.0, vs, tau, x0, v0, dt, dt, r)
    u = consensus_accel(x0 - tau * v0, v0, v0, CHAIN.adjacency, GAINS, 1.0, vs, r)
    np.testing.assert_allclose((res.velocities[1] - v0) / dt, u, rtol=1e-3, atol=1e-3)


def test_closed_loop_converges_below_margin_and_diverges_above():
    tau_star = delay_margin(CHAIN.laplacian, GAINS, 1.0).tau
    slots, vs, x0, v0 = _initial()
    r = offsets_from_slots(slots)
    e0 = formation_error(x0, r)
    ok = simulate_closed_loop(CHAIN.adjacency, GAINS, 1.0, vs, 0.5 * tau_star, x0, v0, 200.0, 0.05, r)
    assert formation_error(ok.positions[-1], r) < 1e-4 * e0
    assert velocity_disagreement(ok.velocities[-1]) < 1e-3
    np.testing.assert_allclose(ok.velocities[-1], np.tile(vs, (9, 1)), atol=1e-3)

    bad = simulate_closed_loop(CHAIN.adjacency, GAINS, 1.0, vs, 1.3 * tau_star, x0, v0, 200.0, 0.05, r)
    err = formation_error(bad.positions, r)
    assert err[-1] > 1e3 * e0  # grows
    late = bad.positions[-400:, 7, 1] - bad.positions[-400:, :, 1].mean(axis=1) - 8000.0
    assert np.sum(np.diff(np.sign(late)) != 0) >= 2  # and oscillates (crossing frequency ω ≈ 1.56 rad/s)


def test_closed_loop_input_validation():
    _, vs, x0, v0 = _initial()
    with pytest.raises(ValueError, match="below the step"):
        simulate_closed_loop(CHAIN.adjacency, GAINS, 1.0, vs, 0.01, x0, v0, 1.0, 0.05)
    with pytest.raises(ValueError, match="tau"):
        simulate_closed_loop(CHAIN.adjacency, GAINS, 1.0, vs, -1.0, x0, v0, 1.0, 0.05)
    with pytest.raises(ValueError, match="k2"):
        ConsensusGains(0.1, -1.0, 0.1)


def test_undelayed_loop_converges():
    slots, vs, x0, v0 = _initial(seed=3, d=1)
    r = offsets_from_slots(slots)
    res = simulate_closed_loop(CHAIN.adjacency, GAINS, 1.0, vs, 0.0, x0, v0, 200.0, 0.05, r)
    assert formation_error(res.positions[-1], r) < 1e-2
