"""Ctrl-C as users deliver it: SIGINT to every process of a run at the same moment, repeatedly.

* ``ros2 launch`` (native): the terminal's SIGINT reaches every node process at once, and launch
  then forwards its own SIGINT to each: every node gets two, ~50 ms apart. Here the node
  processes of the launch file (world_sim, planner, 9 agents, recorder) run in one process group
  and get exactly that, at seeded moments from start-up to mid-flight. Every one must exit 0
  without a traceback, and the bag must be finalized and complete.
* ``./scripts/swarm run --record --foxglove`` in a terminal: SIGINT to the launcher's whole process
  group (every child at once), then the launcher forwards SIGINT to its children: the recorder may
  get two signals while it closes the bag. The bag must always be finalized and readable, and
  every process (the Foxglove bridge included) exits 0.
"""

from __future__ import annotations

import json
import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO
from process_tools import die_with_parent, stop_process_groups
from run_processes import command, describe, specs
from test_bag_integrity import decode_all

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCENARIO = REPO / "config" / "scenario1.yaml"


def _node_commands(tmp_path: Path) -> dict[str, list[str]]:
    """The processes of swarm.launch.py (one per node, the run monitor included), from the run description."""
    description = describe(SCENARIO, tmp_path / "run", "--record", str(tmp_path), "--control-period", "0.4",
                           "--set", "planner:n_particles:=20", "--set", "planner:max_iterations:=20")
    return {name: command(spec) for name, spec in specs(description).items()}


def _dds_started(pid: int) -> bool:
    """Whether a process runs the threads of a DDS participant: its first node exists."""
    try:
        return len(os.listdir(f"/proc/{pid}/task")) >= 12  # measured: 3-7 before the first node, 17 after
    except FileNotFoundError:
        return False


@pytest.mark.parametrize(("seed", "moment"), [(1, "start-up"), (2, "planning"), (3, "flight")])
def test_all_nodes_exit_0_quietly_when_every_process_gets_sigint_at_once(tmp_path, seed, moment):
    bag = tmp_path / "bag"
    processes: dict[str, subprocess.Popen] = {}
    group = 0
    for name, argv in _node_commands(tmp_path).items():
        log = (tmp_path / f"{name}.log").open("w")
        processes[name] = subprocess.Popen(argv, cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
                                           process_group=group, preexec_fn=die_with_parent)
        group = group or processes[name].pid
    chance = random.Random(seed)
    try:
        if moment in ("start-up", "planning"):  # every DDS participant up (a SIGINT during the imports: README)
            deadline = time.monotonic() + 60.0
            while not all(_dds_started(p.pid) for p in processes.values()) and time.monotonic() < deadline:
                time.sleep(0.05)
            # start-up: discovering each other; planning: after the planner's 3 s start-up state wait
            time.sleep(chance.uniform(0.0, 1.0) if moment == "start-up" else chance.uniform(3.2, 4.0))
        else:
            world = tmp_path / "world_sim.log"
            deadline = time.monotonic() + 120.0
            while "simulation clock started" not in world.read_text(errors="replace") and time.monotonic() < deadline:
                time.sleep(0.1)
            time.sleep(chance.uniform(0.5, 4.0))
        assert all(p.poll() is None for p in processes.values()), "a node died before the signal"
        os.killpg(group, signal.SIGINT)  # the terminal's Ctrl-C
        time.sleep(0.05)
        for process in processes.values():  # launch forwards SIGINT to each of its processes
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        codes = {}
        for name, process in processes.items():
            try:
                codes[name] = process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                codes[name] = "hung"
    finally:
        stop_process_groups([processes[name] for name in processes][:1])
    logs = {name: (tmp_path / f"{name}.log").read_text(errors="replace") for name in processes}
    assert codes == dict.fromkeys(processes, 0), {n: logs[n][-1500:] for n, c in codes.items() if c != 0}
    noisy = {name: text[-1500:] for name, text in logs.items() if "Traceback" in text or "Error" in text}
    assert not noisy
    assert (bag / "metadata.yaml").is_file()
    counts = decode_all(bag)  # finalized, and every message deserializes
    if moment == "flight":  # (before the clock starts the recorder may not have found every topic yet)
        assert counts.get("/world/scenario") == 1 and counts.get("/uav0/state", 0) > 0


@pytest.mark.parametrize("seed", [4, 5])
def test_a_group_wide_ctrl_c_of_run_record_always_leaves_a_finalized_bag(tmp_path, seed):
    record = tmp_path / "rec"
    with socket.socket() as probe:  # a free port for the Foxglove bridge, which must stop cleanly too
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    launcher = subprocess.Popen(
        [sys.executable, "-m", "swarm_bringup.launcher", "run", str(SCENARIO), "--algorithm", "straight",
         "--control-period", "0.4", "--record", str(record), "--foxglove", str(port)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
        preexec_fn=die_with_parent)
    try:
        world = record / "logs" / "world_sim.log"
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and not (world.exists() and "simulation clock started" in world.read_text(
                errors="replace")):
            time.sleep(0.1)
        time.sleep(random.Random(seed).uniform(0.5, 5.0))
        for _ in range(2):  # Ctrl-C twice in a row: every process gets it twice, the recorder up to four times
            os.killpg(launcher.pid, signal.SIGINT)
            time.sleep(random.Random(seed).uniform(0.02, 0.3))
        output = launcher.communicate(timeout=120)[0]
    finally:
        stop_process_groups([launcher])
    assert launcher.returncode == 130, output[-2000:]
    assert f"ds.url=ws://127.0.0.1:{port}" in output  # the watch hint names the live view
    summary = json.loads((record / "summary.json").read_text())
    assert summary["stop_reason"] == "interrupted"
    assert summary["process_exit_codes"] == dict.fromkeys(summary["process_exit_codes"], 0), output[-2000:]
    assert "foxglove_bridge" in summary["process_exit_codes"]
    bag = record / "bag"
    assert (bag / "metadata.yaml").is_file(), output[-2000:]
    assert decode_all(bag).get("/uav0/state", 0) > 0
    logs = {path.name: path.read_text(errors="replace") for path in (record / "logs").glob("*.log")}
    assert not {name: text[-1500:] for name, text in logs.items() if "Traceback" in text}
