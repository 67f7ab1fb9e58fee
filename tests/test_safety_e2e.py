"""The safety filter and the plan gate end to end (issue #25): ``swarm run`` with every process.

A plan with infeasible UAVs is refused before the clock starts (exit 3, each UAV's diagnosis
printed); with ``--allow-infeasible`` the generated crossing pattern flown on straight lines (every
path through the centre at the same time: a collision by construction) is kept apart by the agents'
filters alone.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import REPO

from swarm_bringup.run_summary import REFUSED


def run(tmp_path, *args: str, timeout: float = 900.0) -> tuple[int, dict, str]:
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "swarm_bringup.launcher", "run", *args, "--out", str(out)],
                            cwd=REPO, capture_output=True, text=True, timeout=timeout)
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    return result.returncode, summary, result.stdout + result.stderr


@pytest.mark.ros
def test_a_plan_with_infeasible_uavs_is_refused_before_the_clock_starts(tmp_path):
    """Scenario 2 on straight lines: 6 of its 9 paths cross a cylinder's d_safe (the planner's diagnosis)."""
    code, summary, output = run(tmp_path, "config/scenario2.yaml", "--algorithm", "straight",
                                "--agents-per-process", "9", timeout=300)
    assert code == 3, output
    assert summary["stop_reason"] == REFUSED and summary.get("samples", 0) <= 1  # the clock never left t = 0
    lines = [line for line in output.splitlines() if line.startswith("swarm run: plan: UAV")]
    assert len(lines) == len(summary["plan_infeasible"]) == 6, output
    assert "swarm run: plan: UAV 0: obstacle 0 on leg 1: 941.0 m inside d_safe" in lines, output
    assert "refused: 6 infeasible UAVs" in output


@pytest.mark.ros
@pytest.mark.slow
def test_the_filter_alone_keeps_a_straight_line_crossing_apart(tmp_path):
    scenario = tmp_path / "crossing.yaml"
    subprocess.run([sys.executable, "-m", "swarm_analysis.scenario_generator", "--uavs", "6", "--seed", "0",
                    "--pattern", "crossing", "--size", "22", "--out", str(scenario)], cwd=REPO, check=True,
                   capture_output=True, timeout=120)
    code, summary, output = run(tmp_path, str(scenario), "--algorithm", "straight", "--allow-infeasible",
                                "--agents-per-process", "6")
    safety = summary["safety"]
    assert summary["plan_infeasible"], "straight lines through the centre must be infeasible (else no test)"
    assert safety["separation"]["min_margin_m"] >= 0, output
    assert safety["separation"]["breaches"] == 0 and safety["terrain"]["breaches"] == 0
    assert safety["filter"]["changed"] > 0 and safety["filter"]["agents_reporting"] == 6
    assert code == 0 and summary["all_goals_reached"], output
