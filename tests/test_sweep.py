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

from swarm_analysis.sweep import PLAN_LINE, RunJob, main, parse_args, run_one, run_settings, sweep_jobs
from swarm_analysis.sweep_report import summarise
from swarm_analysis.sweep_shards import domain_ids, shard_from_environment


@pytest.mark.parametrize("extra", [
    ["--algorithms", "pso,gradient"],
    ["--algorithms", "pso,pso"],
    ["--seeds", "0"],
    ["--jobs", "30", "--domain-base", "90"],
    ["--scenario", "config/no-such-file.yaml"],
    ["--shard", "2/2"],
    ["--shard", "one/2"],
    ["--condition", "Bad Name:--quiet"],
    ["--condition", "typo:--safety-filtr off"],
    ["--condition", "twice:--quiet", "--condition", "twice:--quiet"],
    ["--scenario", "config/scenario1.yaml", "config/scenario1.yaml"],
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
    assert stats["pso"]["success"]["count"] == 5 and stats["pso"]["success"]["trials"] == 10
    assert 0.2 < stats["pso"]["success"]["interval"][0] < 0.5 < stats["pso"]["success"]["interval"][1] < 0.8
    assert stats["pso"]["a12_fovppso_vs"]["min_uav_separation_m"] == 1.0  # every FO-VPPSO run further apart
    holm = stats["pso"]["holm_p_vs_fovppso"]  # the table's tests: separation, collisions, success
    assert holm["min_uav_separation_m"] == pytest.approx(min(1.0, 3 * p["min_uav_separation_m"]))
    assert all(holm[m] >= p[m] for m in holm if p[m] is not None)
    low, high = stats["fovppso"]["metrics"]["min_uav_separation_m"]["median_interval"]
    assert 1000.0 <= low <= 1004.5 <= high <= 1009.0


def fake_finished_run(out: Path, job: RunJob, args, separation: float) -> None:
    """A run folder as a finished run leaves it (summary.json, planner log, run.json), for --resume to read."""
    folder = out / "runs" / job.name
    (folder / "logs").mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps({
        "all_goals_reached": True, "collided": {}, "stop_reason": "all UAVs arrived",
        "min_uav_separation_m": separation,
        "safety": {"separation": {"breaches": int(separation < 500.0)}, "filter": {"fallbacks": 0}}}))
    (folder / "logs" / "planner.log").write_text(f"[planner]: plan 0 (initial, {job.algorithm}, UAVs [0]): f, "
                                                 f"{1 + job.seed} s wall, x\n")
    (folder / "run.json").write_text(json.dumps({"settings": run_settings(job, args), "domain_id": 80,
                                                 "exit_code": 0}))


def test_shards_merge_into_the_same_report_as_the_unsharded_sweep(tmp_path):
    base = ["--scenario", "config/scenario1.yaml", "--algorithms", "pso,fovppso", "--seeds", "5", "--resume"]
    shares = {"whole": [], "share0": ["--shard", "0/2"], "share1": ["--shard", "1/2"]}
    jobs = {}
    for name, shard in shares.items():
        args = parse_args([*base, *shard, "--out", str(tmp_path / name)])
        jobs[name] = sweep_jobs(args)
        for job in jobs[name]:  # the same runs' results wherever they were flown
            fake_finished_run(tmp_path / name, job, args, 480.0 + 9 * job.seed + 30 * (job.algorithm == "pso"))
        assert main([*base, *shard, "--out", str(tmp_path / name)]) == 0
    assert sorted(jobs["share0"] + jobs["share1"], key=jobs["whole"].index) == jobs["whole"]
    assert not set(jobs["share0"]) & set(jobs["share1"])
    merged = tmp_path / "merged"
    assert main(["--merge", str(tmp_path / "share1"), str(tmp_path / "share0"), "--out", str(merged)]) == 0
    whole, joined = (json.loads((folder / "sweep.json").read_text()) for folder in (tmp_path / "whole", merged))
    assert joined["statistics"] == whole["statistics"]
    assert [{k: v for k, v in r.items() if k != "folder"} for r in joined["runs"]] == \
        [{k: v for k, v in r.items() if k != "folder"} for r in whole["runs"]]
    assert (merged / "sweep.md").read_text() == (tmp_path / "whole" / "sweep.md").read_text()
    assert (merged / "box_min_uav_separation_m.png").is_file()
    assert whole["statistics"]["fovppso"]["runs_below_a_limit"]["count"] == 3  # seeds 0-2 below 500 m

    refused = tmp_path / "refused"
    assert main(["--merge", str(tmp_path / "share0"), "--out", str(refused)]) == 2  # share 1 missing
    assert main(["--merge", str(tmp_path / "share0"), str(tmp_path / "share0"), "--out", str(refused)]) == 2
    other = json.loads((tmp_path / "share1" / "sweep.json").read_text())
    other["code"]["head"] = "0" * 40
    (tmp_path / "share1" / "sweep.json").write_text(json.dumps(other))
    assert main(["--merge", str(tmp_path / "share0"), str(tmp_path / "share1"), "--out", str(refused)]) == 2
    other["code"] = whole["code"]
    other["settings"]["launcher"].append("--allow-infeasible")
    (tmp_path / "share1" / "sweep.json").write_text(json.dumps(other))
    assert main(["--merge", str(tmp_path / "share0"), str(tmp_path / "share1"), "--out", str(refused)]) == 2
    assert not refused.exists()


def test_shares_come_from_slurm_or_kubernetes_and_get_their_own_domain_ids():
    assert shard_from_environment({"SLURM_ARRAY_TASK_ID": "3", "SLURM_ARRAY_TASK_MIN": "1",
                                   "SLURM_ARRAY_TASK_COUNT": "4"}) == (2, 4)
    assert shard_from_environment({"JOB_COMPLETION_INDEX": "0", "SWARM_SHARD_COUNT": "3"}) == (0, 3)
    for env in ({}, {"JOB_COMPLETION_INDEX": "0"}, {"SLURM_ARRAY_TASK_ID": "4", "SLURM_ARRAY_TASK_COUNT": "4"}):
        with pytest.raises(ValueError):
            shard_from_environment(env)
    base = ["--scenario", "config/scenario1.yaml", "--seeds", "1", "--out", "x", "--jobs", "2"]
    assert domain_ids(parse_args(base)) == [80, 81]
    assert domain_ids(parse_args([*base, "--shard", "3/4"])) == [86, 87]
    assert domain_ids(parse_args([*base, "--shard", "11/12"])) == [80 + 22 % 22, 81]  # wrapped into 80..101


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


def test_conditions_are_cells_compared_paired_by_seed(tmp_path):
    base = ["--scenario", "config/scenario1.yaml", "--algorithms", "pso,fovppso", "--seeds", "6", "--resume",
            "--condition", "nominal:", "--condition", "filter-off:--safety-filter off", "--out", str(tmp_path)]
    args = parse_args(base)
    jobs = sweep_jobs(args)
    assert len(jobs) == 24 and jobs[1].name == "nominal-fovppso-seed0" and jobs[2].name == "filter-off-pso-seed0"
    commands = {job.condition: run_settings(job, args) for job in jobs[:4]}
    assert commands["filter-off"][-2:] == ["--safety-filter", "off"] and "--safety-filter" not in commands["nominal"]
    for job in jobs:  # the filter off costs every run 40 m of separation, whatever the seed
        fake_finished_run(tmp_path, job, args, 600.0 + 10 * job.seed - 40.0 * (job.condition == "filter-off"))
    assert main(base) == 0
    report = json.loads((tmp_path / "sweep.json").read_text())
    assert [(c["scenario"], c["condition"]) for c in report["cells"]] == [("scenario1", "nominal"),
                                                                          ("scenario1", "filter-off")]
    assert report["cells"][1]["statistics"]["pso"]["metrics"]["min_uav_separation_m"]["median"] == 585.0
    rows = {(r["algorithm"], r["metric"]): r for r in report["conditions_compared"]}
    separation = rows["pso", "min_uav_separation_m"]
    assert separation["pairs"] == 6 and separation["median_difference"] == -40.0 and separation["a12"] < 0.5
    assert separation["p"] == pytest.approx(0.03125)  # exact signed rank: 6 pairs, all one sign
    assert separation["holm_p"] >= separation["p"] and rows["pso", "success"]["p"] == 1.0  # equal pairs
    page = (tmp_path / "sweep.md").read_text()
    assert "## scenario1, condition filter-off" in page and "filter-off vs nominal" in page
    assert (tmp_path / "box_scenario1_filter-off_min_uav_separation_m.png").is_file()
