"""Tests of the Table 1 campaign (swarm_analysis.campaign_table1) and the bench dispatcher."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import ranksums

from swarm_analysis import bench
from swarm_analysis.campaign_table1 import main as campaign_main
from swarm_analysis.statistics import outcome, ranksum_p

SMALL = ["--dim", "3", "--trials", "6", "--iters", "20", "--particles", "8", "--batch", "4",
         "--functions", "F1,F7,F8", "--seed", "1", "--no-progress"]


def run_small(out: Path, *extra: str) -> dict:
    assert campaign_main([*SMALL, "--out", str(out), *extra]) == 0
    return json.loads((out / "summary.json").read_text())


def read_trials(out: Path) -> list[dict[str, str]]:
    with (out / "trials.csv").open() as stream:
        return list(csv.DictReader(stream))


def test_campaign_writes_consistent_reports(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "t1"
    summary = run_small(out, "--workers", "1")
    rows = read_trials(out)
    assert len(rows) == 3 * 2 * 3 * 6  # algorithms x variants x functions x trials
    assert summary["config"]["trials"] == 6 and not summary["interrupted"]
    assert summary["evaluations"] == len(rows) * 8 * 21 and summary["evaluations_per_s"] > 0
    for variant in ("classic", "shifted"):
        for function in ("F1", "F7", "F8"):
            entry = summary["results"][variant][function]
            assert set(entry["ranksum_p"]) == {"pso", "vppso"}
            assert all(0.0 <= p <= 1.0 for p in entry["ranksum_p"].values())
            for algorithm, stats in entry["algorithms"].items():
                finals = np.array([float(r["final_best"]) for r in rows
                                   if (r["algorithm"], r["variant"], r["function"]) == (algorithm, variant, function)])
                assert finals.size == 6 and stats["trials"] == 6
                assert stats["mean"] == pytest.approx(finals.mean())
                assert stats["std"] == pytest.approx(finals.std(ddof=1))
                assert stats["best"] == finals.min() and stats["worst"] == finals.max()
                assert stats["median"] == pytest.approx(np.median(finals))
                assert stats["best"] >= entry["optimum"] - 1e-9  # never below the known optimum
    wins = summary["win_tie_loss"]["classic"]["pso"]
    assert sum(wins.values()) == 3
    table = (out / "table1.md").read_text()
    assert "| F1 | 0 | 0.0031 ± 0.0023 |" in table and "## Shifted functions" in table
    assert "FO-VPPSO W/T/L: vs PSO" in table
    for figure in ("convergence_classic.png", "convergence_shifted.png", "beta_trace.png"):
        assert (out / figure).stat().st_size > 10_000
    assert "evaluations/s" in capsys.readouterr().out


def test_campaign_numbers_depend_on_seed_not_on_workers(tmp_path: Path) -> None:
    one = run_small(tmp_path / "one", "--workers", "1")
    two = run_small(tmp_path / "two", "--workers", "2")
    assert one["results"] == two["results"]
    other = run_small(tmp_path / "other", "--workers", "1", "--seed", "2")
    assert other["results"] != one["results"]


def test_ranksum_matches_scipy_without_ties_and_is_one_for_identical_samples() -> None:
    rng = np.random.default_rng(0)
    low, high = rng.normal(0.0, 1.0, 40), rng.normal(2.0, 1.0, 40)
    p, u = ranksum_p(low, high)
    assert p == pytest.approx(ranksums(low, high).pvalue, rel=0.05)
    assert p < 1e-6 and outcome(low, high, p, u) == "win" and outcome(high, low, *ranksum_p(high, low)) == "loss"
    zeros = np.zeros(30)
    assert ranksum_p(zeros, zeros)[0] == 1.0 and outcome(zeros, zeros, 1.0, 450.0) == "tie"
    same_median = np.r_[np.zeros(20), np.ones(10)]
    p, u = ranksum_p(same_median, np.r_[np.zeros(20), np.full(10, 5.0)])
    assert outcome(same_median, np.r_[np.zeros(20), np.full(10, 5.0)], 0.01, u) == "win"  # mean rank decides


@pytest.mark.parametrize("argv", [["--trials", "0"], ["--dim", "x"], ["--functions", "F1,F14"],
                                  ["--algorithms", "gradient"], ["--particles", "1"], ["--variants", "twisted"],
                                  ["--seed", "-1"], ["--dim", "1", "--functions", "F5"]])
def test_campaign_rejects_bad_arguments(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stop:
        campaign_main(argv)
    assert stop.value.code == 2
    assert "usage:" in capsys.readouterr().err


def test_dispatcher_runs_the_campaign_by_default_and_rejects_unknown_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert bench.main([*SMALL, "--functions", "F1", "--variants", "classic", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "table1.md").exists()
    assert bench.main(["no-such-benchmark"]) == 2
    assert "unknown benchmark" in capsys.readouterr().err
    assert bench.main(["--help"]) == 0


def test_ctrl_c_writes_partial_reports_and_exits_130(tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    command = [sys.executable, "-m", "swarm_analysis.campaign_table1", "--dim", "30", "--trials", "40",
               "--iters", "400", "--batch", "2", "--workers", "2", "--functions", "F1,F9,F10", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               env=os.environ | {"PYTHONUNBUFFERED": "1"})
    assert process.stderr is not None
    chunks: list[str] = []
    reader = threading.Thread(target=lambda: chunks.extend(
        chunk.decode(errors="replace") for chunk in iter(lambda: os.read(process.stderr.fileno(), 4096), b"")))
    reader.start()
    deadline = time.monotonic() + 120.0  # the first whole batch on the progress bar, however loaded the machine
    while time.monotonic() < deadline and not re.search(r"\| *[1-9]\d*/\d+ \[", "".join(chunks)):
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)
    process.wait(timeout=120)
    reader.join(timeout=10)
    stderr = "".join(chunks)
    assert process.returncode == 130, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] and "partial reports written" in stderr
    rows = read_trials(out)
    assert 0 < len(rows) < 3 * 2 * 3 * 40 and len(rows) % 2 == 0  # whole batches only
    assert summary["evaluations"] == len(rows) * 30 * 401


def test_throughput_script_reports_every_method_against_the_floor(tmp_path: Path) -> None:
    out = tmp_path / "throughput.json"
    result = subprocess.run([sys.executable, "-m", "swarm_analysis.bench", "throughput", "--dim", "5", "--iters", "20",
                             "--repeats", "1", "--trials", "3", "--out", str(out)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    rows = json.loads(out.read_text())["results"]
    assert rows["numpy floor (bare PSO loop)"]["ratio"] == 1.0
    for method in ("pso", "vppso", "fovppso", "fopso"):
        assert rows[method]["seconds"] > 0 and rows[method]["evals_per_s"] > 0
        assert f"{method} batched (3 trials), per trial" in rows
    assert "x floor" in result.stdout
