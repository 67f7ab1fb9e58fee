"""Terrain peak cutoff: the grouped evaluation against the definition, and cutoff=None as before."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from world_sim.scenario import ScenarioError, load_scenario, parse_scenario
from world_sim.terrain import GaussianTerrain

CONFIG = Path(__file__).resolve().parents[1] / "config"
ATOL = 1e-9  # m: summation-order differences only


def _old_peak_values(terrain: GaussianTerrain, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The terrain code before the cutoff existed, verbatim (cutoff=None must stay bit-identical)."""
    exponent = x[..., None] - terrain.centres[:, 0]
    exponent /= terrain.sigmas[:, 0]
    exponent *= exponent
    dy = y[..., None] - terrain.centres[:, 1]
    dy /= terrain.sigmas[:, 1]
    dy *= dy
    exponent += dy
    exponent *= -0.5
    np.exp(exponent, out=exponent)
    exponent *= terrain.amplitudes
    return exponent


def _old_height(terrain: GaussianTerrain, x, y) -> np.ndarray:
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return _old_peak_values(terrain, x, y).sum(axis=-1)


def _old_gradient(terrain: GaussianTerrain, x, y) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    peaks = _old_peak_values(terrain, x, y)
    dzdx = -(peaks * (x[..., None] - terrain.centres[:, 0]) / terrain.sigmas[:, 0] ** 2).sum(axis=-1)
    dzdy = -(peaks * (y[..., None] - terrain.centres[:, 1]) / terrain.sigmas[:, 1] ** 2).sum(axis=-1)
    return dzdx, dzdy


def _definition(terrain: GaussianTerrain, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cutoff model by its definition, every point against every peak: (z, dz/dx, dz/dy)."""
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    ux = x[..., None] - terrain.centres[:, 0]
    uy = y[..., None] - terrain.centres[:, 1]
    d2 = (ux / terrain.sigmas[:, 0]) ** 2 + (uy / terrain.sigmas[:, 1]) ** 2
    values = terrain.amplitudes * np.exp(-0.5 * d2)
    values = np.where(d2 > terrain.cutoff**2, 0.0, values)
    return (values.sum(axis=-1), -(values * ux / terrain.sigmas[:, 0] ** 2).sum(axis=-1),
            -(values * uy / terrain.sigmas[:, 1] ** 2).sum(axis=-1))


def _assert_matches_definition(terrain: GaussianTerrain, x, y) -> None:
    z, dzdx, dzdy = _definition(terrain, x, y)
    height = terrain.height(x, y)
    gx, gy = terrain.gradient(x, y)
    assert height.shape == z.shape and gx.shape == z.shape and gy.shape == z.shape
    np.testing.assert_allclose(height, z, rtol=0, atol=ATOL)
    np.testing.assert_allclose(gx, dzdx, rtol=0, atol=ATOL)
    np.testing.assert_allclose(gy, dzdy, rtol=0, atol=ATOL)


def _big_world(seed: int = 0, cutoff: float | None = 6.0) -> GaussianTerrain:
    """The generator's 200-UAV world: 98 peaks over 30 km x 209 km."""
    rng = np.random.default_rng(seed)
    return GaussianTerrain(rng.uniform(200.0, 1200.0, 98), rng.uniform(0.0, 1.0, (98, 2)) * [30_000.0, 209_000.0],
                           rng.uniform(1500.0, 4000.0, (98, 2)), cutoff=cutoff)


def _path_samples(waypoints: np.ndarray, per_leg: int = 20) -> np.ndarray:
    """(n, K, 3) waypoints -> (n, K-1, per_leg, 3) samples along the legs, as the planner's cost."""
    t = np.linspace(0.0, 1.0, per_leg)[None, None, :, None]
    return waypoints[:, :-1, None] + t * (waypoints[:, 1:, None] - waypoints[:, :-1, None])


def _near_radius(terrain: GaussianTerrain, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n points at the cutoff radius of random peaks, within a few ulps inside or outside it."""
    peak = rng.integers(0, len(terrain.amplitudes), n)
    angle = rng.uniform(0.0, 2 * math.pi, n)
    radius = terrain.cutoff * (1.0 + rng.choice([-1e-15, -2e-16, 0.0, 2e-16, 1e-15, 1e-12, -1e-12], n))
    return (terrain.centres[peak, 0] + radius * np.cos(angle) * terrain.sigmas[peak, 0],
            terrain.centres[peak, 1] + radius * np.sin(angle) * terrain.sigmas[peak, 1])


def test_a_peak_counts_inside_its_cutoff_and_is_zero_beyond():
    one = GaussianTerrain([1000.0], [[0.0, 0.0]], [[2_000.0, 4_000.0]], cutoff=3.0)
    assert one.height(5_800.0, 0.0) == pytest.approx(1000.0 * math.exp(-0.5 * 2.9**2), rel=1e-14)
    assert one.height(6_200.0, 0.0) == 0.0
    assert one.height(0.0, 12_000.0) == pytest.approx(1000.0 * math.exp(-4.5), rel=1e-14)  # exactly c: counts
    assert one.height(4_300.0, 8_400.0) == 0.0  # 2.15^2 + 2.1^2 > 9, though each axis alone is within 3
    assert one.height(4_200.0, 8_400.0) == pytest.approx(1000.0 * math.exp(-0.5 * 8.82), rel=1e-14)
    assert one.gradient(6_200.0, 0.0) == (0.0, 0.0)
    dzdx, _ = one.gradient(5_800.0, 0.0)
    assert dzdx == pytest.approx(-1000.0 * math.exp(-0.5 * 2.9**2) * 5_800.0 / 2_000.0**2, rel=1e-12)


@pytest.mark.parametrize("name", ["scenario1", "scenario2", "scenario_wind"])
def test_without_cutoff_bit_identical_to_before(name):
    terrain = load_scenario(CONFIG / f"{name}.yaml").terrain
    assert terrain.cutoff is None
    rng = np.random.default_rng(3)
    for shape in [(), (7,), (40, 4, 20), (5, 1, 3)]:
        x, y = rng.uniform(-5_000, 35_000, shape), rng.uniform(-5_000, 35_000, shape)
        assert np.array_equal(terrain.height(x, y), _old_height(terrain, x, y))
        for new, old in zip(terrain.gradient(x, y), _old_gradient(terrain, x, y), strict=True):
            assert np.array_equal(new, old)
    grid = terrain.height(np.zeros((4, 1)), np.arange(5.0)[None] * 1000)  # broadcasting as before
    assert np.array_equal(grid, _old_height(terrain, np.zeros((4, 1)), np.arange(5.0)[None] * 1000))


def test_big_world_batches_match_the_definition():
    terrain = _big_world()
    rng = np.random.default_rng(7)
    start, goal = np.array([0.0, 104_500.0, 300.0]), np.array([27_000.0, 104_500.0, 1_500.0])
    straight = start + np.linspace(0.0, 1.0, 5)[:, None] * (goal - start)
    close = straight + rng.normal(0.0, [150.0, 150.0, 50.0], (40, 5, 3)) * np.array([0, 1, 1, 1, 0])[:, None]
    anywhere = rng.uniform([0.0, 0.0, 0.0], [30_000.0, 209_000.0, 3_000.0], (40, 5, 3))
    anywhere[:, 0], anywhere[:, -1] = start, goal
    for waypoints in (close, anywhere):
        samples = _path_samples(waypoints)
        _assert_matches_definition(terrain, samples[..., 0], samples[..., 1])
        z, _, _ = _definition(terrain, samples[..., 0], samples[..., 1])
        np.testing.assert_allclose(terrain.clearance(samples), samples[..., 2] - z, rtol=0, atol=ATOL)
        # and the cutoff model stays within the dropped tails of Eq. (2)
        exact = _big_world(cutoff=None).clearance(samples)
        assert np.max(np.abs(terrain.clearance(samples) - exact)) < 98 * 1200.0 * math.exp(-18.0)
    grouped, _ = terrain._near_pairs(*(s.reshape(40, -1) for s in (close[..., 0], close[..., 1])))
    assert len(grouped) < 40 * 98 / 3  # close paths are paired with few peaks


def test_points_at_the_cutoff_radius_rows_over_the_whole_world_and_single_points():
    terrain = _big_world(seed=2)
    rng = np.random.default_rng(11)
    x, y = _near_radius(terrain, rng, 600)
    d2 = (((x[:, None] - terrain.centres[:, 0]) / terrain.sigmas[:, 0]) ** 2
          + ((y[:, None] - terrain.centres[:, 1]) / terrain.sigmas[:, 1]) ** 2)
    on_edge = np.abs(d2 - 36.0) < 1e-9
    assert np.any(on_edge & (d2 <= 36.0)) and np.any(on_edge & (d2 > 36.0))  # both sides are exercised
    _assert_matches_definition(terrain, x, y)  # one group
    _assert_matches_definition(terrain, x.reshape(30, 20), y.reshape(30, 20))  # local groups
    _assert_matches_definition(terrain, x.reshape(3, 10, 20), y.reshape(3, 10, 20))  # world-wide groups
    for i in range(0, 600, 37):
        _assert_matches_definition(terrain, x[i], y[i])  # scalars
        _assert_matches_definition(terrain, x[i:i + 1], y[i:i + 1])
    wide = rng.uniform([-50_000.0, -50_000.0], [80_000.0, 260_000.0], (8, 50, 2))  # beyond the world too
    _assert_matches_definition(terrain, wide[..., 0], wide[..., 1])


@settings(max_examples=150, deadline=None)
@given(n_peaks=st.integers(0, 12), cutoff=st.floats(0.3, 8.0), seed=st.integers(0, 2**32 - 1),
       shape=st.sampled_from([(), (1,), (9,), (1, 1), (6, 5), (4, 3, 2), (2, 1, 1, 7)]),
       spread=st.sampled_from([10.0, 1_000.0, 30_000.0]))
def test_grouped_evaluation_equals_the_definition(n_peaks, cutoff, seed, shape, spread):
    rng = np.random.default_rng(seed)
    terrain = GaussianTerrain(rng.uniform(0.0, 1500.0, n_peaks), rng.uniform(0.0, 20_000.0, (n_peaks, 2)),
                              rng.uniform(100.0, 4_000.0, (n_peaks, 2)), cutoff=cutoff)
    size = math.prod(shape)
    centre = rng.uniform(-5_000.0, 25_000.0, (1, 2))
    points = centre + rng.uniform(-spread, spread, (size, 2))
    if n_peaks:  # half the points on a cutoff radius
        edge_x, edge_y = _near_radius(terrain, rng, size)
        on_edge = rng.random(size) < 0.5
        points[on_edge] = np.stack([edge_x, edge_y], axis=1)[on_edge]
    _assert_matches_definition(terrain, points[:, 0].reshape(shape), points[:, 1].reshape(shape))


def test_broadcasting_empty_flat_and_nan():
    terrain = _big_world(seed=4)
    grid = terrain.height(np.linspace(0, 30_000, 7)[:, None], np.linspace(0, 209_000, 9)[None])
    _assert_matches_definition(terrain, np.linspace(0, 30_000, 7)[:, None], np.linspace(0, 209_000, 9)[None])
    assert grid.shape == (7, 9)
    for shape in [(0,), (0, 5), (3, 0)]:
        assert terrain.height(np.zeros(shape), np.zeros(shape)).shape == shape
        assert all(g.shape == shape for g in terrain.gradient(np.zeros(shape), np.zeros(shape)))
    flat = GaussianTerrain(np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)), cutoff=6.0)
    assert np.all(flat.height(np.ones((2, 3)), np.ones((2, 3))) == 0.0)
    x = np.array([[1_000.0, np.nan, 5_000.0], [10_000.0, 20_000.0, 25_000.0]])
    y = np.array([[100_000.0, 100_000.0, np.nan], [5_000.0, 100_000.0, 200_000.0]])
    height = terrain.height(x, y)
    z, _, _ = _definition(terrain, x, y)
    assert np.array_equal(np.isnan(height), np.isnan(z)) and np.isnan(height[0, 1]) and np.isnan(height[0, 2])
    np.testing.assert_allclose(height[~np.isnan(z)], z[~np.isnan(z)], rtol=0, atol=ATOL)


@pytest.mark.parametrize("cutoff", [0, -1.0, math.nan, math.inf, True, "6"])
def test_bad_cutoff_is_refused(cutoff):
    with pytest.raises(ValueError, match="cutoff"):
        GaussianTerrain([1.0], [[0.0, 0.0]], [[1.0, 1.0]], cutoff=cutoff)


def _scenario1_data() -> dict:
    return yaml.safe_load((CONFIG / "scenario1.yaml").read_text())


def test_scenario_cutoff_sigmas_is_parsed_in_sigmas():
    data = _scenario1_data()
    data["terrain"]["cutoff_sigmas"] = 6  # km file: the cutoff is not a length
    terrain = parse_scenario(data, "s.yaml").terrain
    assert terrain.cutoff == 6.0 and isinstance(terrain.cutoff, float)
    plain = load_scenario(CONFIG / "scenario1.yaml").terrain
    assert np.array_equal(terrain.amplitudes, plain.amplitudes) and np.array_equal(terrain.sigmas, plain.sigmas)
    x, y = np.meshgrid(np.linspace(-1_000, 31_000, 33), np.linspace(0, 30_000, 31))
    assert np.max(np.abs(terrain.height(x, y) - plain.height(x, y))) < 6 * 2_000.0 * math.exp(-18.0)


@pytest.mark.parametrize("value", [0, -6, "six", True, None, [6], math.inf])
def test_scenario_bad_cutoff_sigmas_names_the_key(value):
    data = copy.deepcopy(_scenario1_data())
    data["terrain"]["cutoff_sigmas"] = value
    with pytest.raises(ScenarioError) as error:
        parse_scenario(data, "s.yaml")
    assert error.value.key == "terrain.cutoff_sigmas" and "terrain.cutoff_sigmas" in str(error.value)


def test_scenario_unknown_terrain_key_lists_cutoff_sigmas():
    data = _scenario1_data()
    data["terrain"]["cutoff"] = 6
    with pytest.raises(ScenarioError, match="cutoff_sigmas") as error:
        parse_scenario(data, "s.yaml")
    assert error.value.key == "terrain.cutoff"
