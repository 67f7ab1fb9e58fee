"""A formation derived from any N-UAV scenario (uav_agent.derived_formation) and its use by `run`."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from conftest import REPO

from uav_agent.derived_formation import body_offsets, derived_formation, lateral_chain
from uav_agent.formation_config import parse_config

BASE = yaml.safe_load((REPO / "config" / "formation.yaml").read_text())


def test_the_chain_follows_the_lateral_order_of_the_starts():
    # flying +x: "left" is +y; the starts are listed out of lateral order
    starts = np.array([[0.0, 0.0, 0.0], [0.0, -2000.0, 0.0], [0.0, 4000.0, 0.0], [0.0, 2000.0, 0.0]])
    goals = starts + np.array([20000.0, 0.0, 1000.0])
    assert lateral_chain(starts, goals) == [(1, 0), (0, 3), (3, 2)]
    offsets = body_offsets(starts, goals, leader=0)
    np.testing.assert_allclose(offsets[:, 1], [0.0, -2000.0, 4000.0, 2000.0])
    np.testing.assert_allclose(offsets[:, [0, 2]], 0.0, atol=1e-9)


def test_the_chain_turns_with_the_heading():
    starts = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0], [-1000.0, 0.0, 0.0]])
    goals = starts + np.array([0.0, 30000.0, 0.0])  # flying +y: "left" is -x
    assert lateral_chain(starts, goals) == [(1, 0), (0, 2)]


def test_a_derived_formation_is_a_valid_configuration_with_the_base_gains():
    n = 20
    starts = np.column_stack([np.zeros(n), np.arange(n) * 1000.0, np.zeros(n)])
    document = derived_formation(BASE, np.arange(n), starts, starts + np.array([30000.0, 0.0, 1000.0]))
    config = parse_config(document)
    assert config.graph.n == n and len(document["graph"]["edges"]) == n - 1
    assert config.gains == parse_config(BASE).gains and config.tau == parse_config(BASE).tau
    assert config.leader == 0


def test_run_refuses_a_delay_above_the_margin_of_the_derived_formation(tmp_path):
    base = dict(BASE)
    base["consensus"] = dict(BASE["consensus"], tau=50.0)  # far above any margin of these gains
    formation = tmp_path / "formation.yaml"
    formation.write_text(yaml.safe_dump(base))
    code = (f"import sys; from pathlib import Path; from swarm_bringup import launcher, run_description; "
            f"run_description.DEFAULT_FORMATION = Path({str(formation)!r}); "
            f"sys.exit(launcher.main(['run', 'tests/data/swarm30.yaml', '--out', {str(tmp_path / 'run')!r}]))")
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "delay margin" in result.stderr and "tau = 50" in result.stderr
    assert "formation derived for 30 UAVs" in result.stdout
    assert not (tmp_path / "run" / "logs").exists()  # no process was started


@pytest.mark.ros
@pytest.mark.slow
def test_a_30_uav_scenario_flies_without_a_formation_file(tmp_path):
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "swarm_bringup.launcher", "run", "tests/data/swarm30.yaml",
                             "--algorithm", "straight", "--allow-infeasible", "--agents-per-process", "10",
                             "--timeout", "10",
                             "--out", str(out)], cwd=REPO, capture_output=True, text=True, timeout=600)
    summary = json.loads((out / "summary.json").read_text())
    assert "formation derived for 30 UAVs" in result.stdout, result.stdout + result.stderr
    assert parse_config(yaml.safe_load((out / "formation.yaml").read_text())).graph.n == 30
    assert summary["stop_reason"] == "simulated-time timeout" and summary["samples"] == 101, summary
    assert set(summary["process_exit_codes"].values()) == {0}, summary["process_exit_codes"]
    assert not any(summary["collided"].values())
