"""Delay margin τ*: closed form vs frequency sweep vs rightmost roots vs simulation; the CLI."""

import json
from pathlib import Path

import numpy as np
import pytest

from uav_agent.consensus import ConsensusGains, formation_error, offsets_from_slots, simulate_closed_loop
from uav_agent.consensus_cli import main
from uav_agent.delay_margin import characteristic_roots, delay_margin, mode_delay_margin, spectral_abscissa
from uav_agent.formation_config import load_config
from uav_agent.graph import Graph, chain_graph, path_graph, ring_graph, star_graph

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "formation.yaml"
GAINS = ConsensusGains(k1=0.1, k2=0.4, k3=0.2)
CHAIN = chain_graph([8, 6, 4, 2, 0, 1, 3, 5, 7])


def test_mode_root_lies_on_imaginary_axis():
    lam, k1, k2, a = 2.5, 0.3, 0.5, 0.2
    tau, w = mode_delay_margin(lam, k1, k2, a)
    s = 1j * w
    assert abs(s * s + a * s + lam * (k2 * s + k1) * np.exp(-s * tau)) < 1e-12
    assert 0 < tau < np.inf


@pytest.mark.parametrize("graph", [path_graph(6), ring_graph(7), star_graph(5), CHAIN], ids=str)
def test_analytic_matches_sweep(graph):
    a = delay_margin(graph.laplacian, GAINS, 0.7)
    s = delay_margin(graph.laplacian, GAINS, 0.7, method="sweep")
    assert a.method == "analytic" and s.method == "sweep"
    assert a.tau == pytest.approx(s.tau, rel=1e-9)
    assert a.omega == pytest.approx(s.omega, rel=1e-9)
    assert a.eigenvalue.real == pytest.approx(graph.laplacian_eigenvalues().max())  # λ_max is critical here


def test_config_margin_brackets_rightmost_root_sign_change():
    dm = delay_margin(CHAIN.laplacian, GAINS, 1.0)
    assert dm.tau == pytest.approx(0.98752, abs=1e-4)
    assert spectral_abscissa(CHAIN.laplacian, GAINS, 1.0, 0.95 * dm.tau) < 0
    assert spectral_abscissa(CHAIN.laplacian, GAINS, 1.0, 1.05 * dm.tau) > 0
    # at τ* a root pair sits on the imaginary axis at ±iω
    roots = characteristic_roots(CHAIN.laplacian, GAINS, 1.0, dm.tau)
    assert np.min(np.abs(roots - 1j * dm.omega)) < 1e-6


def test_general_h_only_leader_knows_vs():
    h = np.zeros(9)
    h[0] = 1.0
    dm = delay_margin(CHAIN.laplacian, GAINS, h)
    assert dm.method == "sweep"
    assert 0 < dm.tau < delay_margin(CHAIN.laplacian, GAINS, 1.0).tau
    assert spectral_abscissa(CHAIN.laplacian, GAINS, h, 0.97 * dm.tau) < 0
    assert spectral_abscissa(CHAIN.laplacian, GAINS, h, 1.03 * dm.tau) > 0
    with pytest.raises(ValueError, match="analytic"):
        delay_margin(CHAIN.laplacian, GAINS, h, method="analytic")


def test_directed_ring_complex_eigenvalues():
    g = Graph.from_edges(5, [[(i + 1) % 5, i] for i in range(5)], directed=True)
    a = delay_margin(g.laplacian, GAINS, 1.0)
    s = delay_margin(g.laplacian, GAINS, 1.0, method="sweep")
    assert a.method == "analytic" and abs(a.eigenvalue.imag) > 0
    assert a.tau == pytest.approx(s.tau, rel=1e-8)
    assert (
        spectral_abscissa(g.laplacian, GAINS, 1.0, 0.97 * a.tau)
        < 0
        < spectral_abscissa(g.laplacian, GAINS, 1.0, 1.03 * a.tau)
    )


def test_degenerate_cases():
    assert delay_margin(CHAIN.laplacian, ConsensusGains(0.0, 0.0, 0.2), 1.0).tau == np.inf
    assert mode_delay_margin(0.0, 1.0, 1.0, 1.0) == (np.inf, 0.0)
    with pytest.raises(ValueError, match="method"):
        delay_margin(CHAIN.laplacian, GAINS, 1.0, method="newton")


def test_simulation_brute_force_around_margin():
    """1-D Eq. (16) runs: error shrinks at 0.95 τ*, grows at 1.05 τ*."""
    tau_star = delay_margin(CHAIN.laplacian, GAINS, 1.0).tau
    rng = np.random.default_rng(7)
    slots = np.array([0, 2, -2, 4, -4, 6, -6, 8, -8], dtype=float)[:, None] * 1000.0
    r = offsets_from_slots(slots)
    x0 = slots + rng.normal(0, 100, slots.shape)
    v0 = 40.0 + rng.normal(0, 5, slots.shape)
    finals = []
    for factor in (0.95, 1.05):
        res = simulate_closed_loop(CHAIN.adjacency, GAINS, 1.0, [40.0], factor * tau_star, x0, v0, 250.0, 0.05, r)
        err = formation_error(res.positions, r)
        finals.append(err[-200:].max() / err[0])
    assert finals[0] < 0.05 < 1.0 < finals[1]


def test_simulated_growth_rate_matches_rightmost_root():
    """Envelope of the Eq. (16) simulation at 1.2 τ* grows at the rate of the rightmost root."""
    tau = 1.2 * delay_margin(CHAIN.laplacian, GAINS, 1.0).tau
    slots = np.array([0, 2, -2, 4, -4, 6, -6, 8, -8], dtype=float)[:, None] * 1000.0
    x0 = slots + np.random.default_rng(5).normal(0, 100, slots.shape)
    res = simulate_closed_loop(CHAIN.adjacency, GAINS, 1.0, [40.0], tau, x0, np.full((9, 1), 40.0), 150.0, 0.02, None)
    err = formation_error(res.positions, offsets_from_slots(slots))
    window = round(20.0 / 0.02)  # envelope = max over 20 s windows (> 4 oscillation periods)
    rate = np.log(err[-window:].max() / err[-4 * window : -3 * window].max()) / 60.0
    assert rate == pytest.approx(spectral_abscissa(CHAIN.laplacian, GAINS, 1.0, tau), rel=0.05)


# --- CLI ------------------------------------------------------------------------------------------


def test_cli_prints_margin_and_writes_json(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert main(["--config", str(CONFIG), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "n = 9" in text and "connected: yes" in text and "tau* = 0.9875 s" in text
    assert "0.1206" in text and "3.8794" in text
    data = json.loads(out.read_text())
    assert data["n"] == 9 and data["connected"] and data["stable"]
    assert data["tau_star"] == pytest.approx(0.98752, abs=1e-4)
    assert len(data["edges"]) == 8


def test_cli_tau_override_and_figure(tmp_path, capsys):
    fig = tmp_path / "fig.png"
    assert main(["--config", str(CONFIG), "--tau", "1.2", "--figure", str(fig)]) == 0
    text = capsys.readouterr().out
    assert "UNSTABLE" in text and fig.stat().st_size > 10_000
    assert "simulated tau = 0.5 tau*" in text and "simulated tau = 1.2 tau*" in text


def _write(tmp_path, old, new):
    path = tmp_path / "bad.yaml"
    text = CONFIG.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("k1: 0.1 ", "k1: -0.1 ", "consensus.k1: must be a finite number ≥ 0"),
        ("k2: 0.4 ", "k2: fast ", "consensus.k2: must be a finite number"),
        ("    - [6, 8]", "    - [6, 9]", "graph.edges[7]: node index 9"),
        ("n_uav: 9", "n_uav: 8", "graph.edges[7]: node index 8 must be an integer in 0..7"),
        ("    - [0.0, -8000.0, 0.0]\n", "", "formation.offsets: must be finite numbers with shape (9, 3)"),
        ("h: 1.0 ", "h: 2.0 ", "consensus.h: must be a number or 9 numbers in [0, 1]"),
        ("tau: 0.2 ", "delay: 0.2 ", "consensus: unknown key(s) ['delay']"),
        ("  leader: 0 ", "  leader: 12 ", "leader_follower.leader: must be null or a UAV index"),
        ("seed: 0 ", "seed: -1 ", "simulation.seed: must be an integer ≥ 0"),
    ],
)
def test_cli_bad_config_names_file_key_rule(tmp_path, capsys, old, new, message):
    path = _write(tmp_path, old, new)
    assert main(["--config", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and message in err
    assert err.count("\n") == 1  # one message


def test_cli_bad_file_and_arguments(tmp_path, capsys):
    assert main(["--config", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml: cannot read file" in capsys.readouterr().err
    broken = tmp_path / "broken.yaml"
    broken.write_text("graph: [unclosed\n")
    assert main(["--config", str(broken)]) == 2
    assert "not valid YAML" in capsys.readouterr().err
    assert main(["--config", str(CONFIG), "--tau", "-1"]) == 2
    assert main(["--bogus"]) == 2
    assert main(["--tau", "abc"]) == 2


def test_load_config_values():
    cfg = load_config(CONFIG)
    assert cfg.graph.n == 9 and not cfg.graph.directed
    assert cfg.gains == GAINS and cfg.tau == 0.2
    np.testing.assert_array_equal(cfg.h, np.ones(9))
    assert cfg.offsets[7, 1] == 8000.0 and cfg.offsets[8, 1] == -8000.0
    assert cfg.leader == 0 and cfg.formation_gains.kp == 0.02
