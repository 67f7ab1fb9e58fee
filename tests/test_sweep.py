"""The closed-loop sweep (swarm_analysis.sweep): argument errors, statistics, and a small real sweep."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path
from queue import Queue

import numpy as np
import pytest
from conftest import REPO

from swarm_analysis.sweep import PLAN_LINE, RunJob, parse_args, run_one, run_settings, summarise


@pytest.mark.parametrize("extra", [
    ["--algorithms", "pso,gradient"],
    ["--algorithms", "pso,pso"],
    ["--seeds", "0"],
    ["--jobs", "30", "--domain-base", "90"],
    ["--scenario", "config/no-such-file.yaml"],
])
def test_bad_arguments_exit_2_with_a_message(tmp_path, extra):
    command = [sys.executable, "-m", "swarm_analysis.sweep", "--scenario", "config/scenario1.yaml", "--seeds", "2",
               "--out", str(tmp_path), *extra]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "error" in result.stderr, result.stderr
    assert not (tmp_path / "sweep.json").exists()


def test_statistics_and_rank_sum_against_fovppso():
    records = [{"algorithm": "fovppso", "seed": s, "success": True, "min_uav_separation_m": 1000.0 + s,
                "collisions": 0} for s in range(10)]
    records += [{"algorithm": "pso", "seed": s, "success": s % 2 == 0, "min_uav_separation_m": 100.0 + s,
                 "collisions": s % 2} for s in range(10)]
    records.append({"algorithm": "pso", "seed": 10, "failed": "launcher exit -9"})
    records.append({"algorithm": "pso", "seed": 11, "refused": True})  # the world refused its plan: no flight
    stats = summarise(records, ["pso", "fovppso"])
    assert stats["pso"]["runs"] == 10 and stats["pso"]["failed"] == 1 and stats["pso"]["refused"] == 1
    assert stats["fovppso"]["refused"] == 0
    assert stats["pso"]["success_rate"] == 0.5 and stats["fovppso"]["success_rate"] == 1.0
    assert stats["fovppso"]["metrics"]["min_uav_separation_m"]["median"] == pytest.approx(1004.5)
    p = stats["pso"]["ranksum_p_vs_fovppso"]
    assert p["min_uav_separation_m"] < 1e-3 and 0.0 < p["success"] < 0.05
    assert stats["pso"]["metrics"]["formation_rms_error_m"] == {"n": 0}
    assert "ranksum_p_vs_fovppso" not in stats["fovppso"]


def test_resume_reads_back_only_a_run_finished_with_the_same_settings(tmp_path):
    base = ["--scenario", "config/scenario1.yaml", "--seeds", "1", "--out", str(tmp_path), "--resume"]
    args = parse_args([*base, "--set", "planner:n_particles:=10"])
    job = RunJob("pso", 0)
    folder = tmp_path / "runs" / job.name
    (folder / "logs").mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps({"all_goals_reached": True, "collided": {"3": False},
                                                     "stop_reason": "all UAVs arrived", "min_uav_separation_m": 612.5}))
    (folder / "logs" / "planner.log").write_text("[planner]: plan 0 (initial, pso, UAVs [0]): f, 2.5 s wall, x\n")
    (folder / "run.json").write_text(json.dumps({"settings": run_settings(job, args), "domain_id": 81,
                                                 "exit_code": 0}))
    stop = threading.Event()
    record = run_one(job, args, Queue(), stop)
    assert record["resumed"] and record["success"] and record["domain_id"] == 81
    assert record["min_uav_separation_m"] == 612.5 and record["planning_wall_s"] == 2.5
    other_args = parse_args([*base, "--set", "planner:n_particles:=11"])
    stop.set()  # other settings: not read back; a stopping sweep starts nothing and leaves the folder alone
    assert run_one(job, other_args, Queue(), stop)["failed"] == "not started (interrupted)"
    assert (folder / "run.json").exists()
    assert run_settings(job, other_args) != run_settings(job, args)
    assert run_settings(job, parse_args([*base, "--agents-per-process", "1"])) != run_settings(job, parse_args(base))


def test_planning_time_is_read_from_the_planner_log():
    line = ("[INFO] [1797375915.57] [planner]: plan 0 (initial, pso, UAVs [0, 1]): fitness 313.385, "
            "7/9 feasible, 4.22 s wall, departing t=0.0 s")
    assert [float(m.group(1)) for m in PLAN_LINE.finditer(line + "\n" + line.replace("4.22", "0.5"))] == [4.22, 0.5]


@pytest.mark.ros
@pytest.mark.slow
def test_a_small_sweep_through_the_running_system(tmp_path):
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "swarm_analysis.sweep", "--scenario", "config/scenario1.yaml",
               "--algorithms", "pso,fovppso", "--seeds", "2", "--jobs", "2", "--timeout", "20", "--allow-infeasible",
               "--set", "planner:max_iterations:=10", "--set", "planner:n_particles:=10", "--out", str(out)]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    report = json.loads((out / "sweep.json").read_text())
    assert [(r["algorithm"], r["seed"]) for r in report["runs"]] == [("pso", 0), ("pso", 1), ("fovppso", 0),
                                                                    ("fovppso", 1)]
    assert all("failed" not in r for r in report["runs"]), report["runs"]
    assert {r["domain_id"] for r in report["runs"]} <= {80, 81}
    assert all(r["stop_reason"] == "simulated-time timeout" and r["planning_wall_s"] > 0 for r in report["runs"])
    assert all(r["limit_breaches"] is not None and r["filter_fallbacks"] is not None for r in report["runs"])
    for run in report["runs"]:
        assert (out / "runs" / f"{run['algorithm']}-seed{run['seed']}" / "summary.json").is_file()
    stats = report["statistics"]
    assert stats["pso"]["runs"] == 2 and np.isfinite(stats["pso"]["metrics"]["total_flown_length_km"]["median"])
    assert set(stats["pso"]["ranksum_p_vs_fovppso"]) >= {"min_uav_separation_m", "success"}
    assert (out / "sweep.md").read_text().startswith("# Closed-loop sweep")
    assert (out / "box_total_flown_length_km.png").is_file()

    # --resume reads the finished runs back (nothing is flown again) and gives the same statistics
    logs = {run["folder"]: (out / "runs" / f"{run['algorithm']}-seed{run['seed']}" / "launcher.log").stat().st_mtime_ns
            for run in report["runs"]}
    again = subprocess.run([*command, "--resume"], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "4 runs (4 read back)" in again.stdout, again.stdout[-2000:] + again.stderr
    resumed = json.loads((out / "sweep.json").read_text())
    assert resumed["statistics"] == stats and all(r["resumed"] for r in resumed["runs"])
    assert {folder: (Path(folder) / "launcher.log").stat().st_mtime_ns for folder in logs} == logs
