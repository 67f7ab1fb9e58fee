"""Bag integrity: SIGINT/SIGTERM to the whole run or to the recorder alone, at a random (seeded)
moment; the bag is always readable, and when the whole run is stopped every message published on
a reliable topic (publisher-side counters printed by the nodes at shutdown) is in the bag."""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RELIABLE_PREFIXES = ("/swarm/plan", "/swarm/planner_progress", "/world/events", "/world/scenario",
                     "/world/markers_static")


def _pids_running(fragment: str) -> list[int]:
    pids = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if fragment in text and "python" in text:
            pids.append(int(cmdline.parent.name))
    return pids


def decode_all(bag: Path) -> dict[str, int]:
    """Deserialize every message of a bag; message counts per topic."""
    from rosbags.highlevel import AnyReader

    from swarm_bringup.recorder_node import swarm_typestore

    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=swarm_typestore()) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts


def _published(log: Path) -> dict[str, int]:
    lines = [line for line in log.read_text(errors="replace").splitlines() if line.startswith("published ")]
    assert lines, f"no publisher counters in {log}"
    return json.loads(lines[-1][len("published "):])


@pytest.mark.parametrize(("target", "sig", "seed"), [("run", signal.SIGINT, 1), ("run", signal.SIGTERM, 2),
                                                     ("recorder", signal.SIGTERM, 3),
                                                     ("recorder", signal.SIGINT, 4)])
def test_bag_survives_signals(tmp_path, target, sig, seed):
    from swarm_analysis.report import read_bag

    record = tmp_path / "rec"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--algorithm", "straight",
         "--model", "double_integrator", "--rtf", "40", "--record", str(record)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    bag, logs = record / "bag", record / "logs"

    def started() -> bool:
        world = logs / "world_sim.log"
        recorder = logs / "recorder.log"
        if not (world.exists() and recorder.exists()):
            return False
        topics = [int(n) for n in re.findall(r"recording (\d+) topics", recorder.read_text(errors="replace"))]
        return "simulation clock started" in world.read_text(errors="replace") and max(topics, default=0) >= 40

    deadline = time.monotonic() + 180.0
    while time.monotonic() < deadline and not started():
        time.sleep(0.2)
    time.sleep(random.Random(seed).uniform(1.0, 8.0))  # somewhere in the flight
    if target == "run":
        launcher.send_signal(sig)
    else:
        pids = _pids_running(f"output:={bag.resolve()}")
        assert pids, "recorder process not found"
        for pid in pids:
            os.kill(pid, sig)
    output = launcher.communicate(timeout=120)[0]
    # 130: interrupted (the run was signalled); 1: "process exited" (the recorder was)
    assert launcher.returncode == (130 if target == "run" else 1), output[-2000:]
    summary = json.loads((record / "summary.json").read_text())
    assert summary["stop_reason"] == ("interrupted" if target == "run" else "process exited")
    assert (bag / "metadata.yaml").is_file(), output[-2000:]
    counts = decode_all(bag)  # every message of every topic deserializes: the bag is complete
    assert counts.get("/uav0/state", 0) > 0 and counts.get("/world/scenario") == 1
    if target == "run":
        contents = read_bag(bag)
        sent = {**_published(logs / "world_sim.log"), **_published(logs / "planner.log")}
        reliable = {topic: count for topic, count in sent.items()
                    if topic.startswith(RELIABLE_PREFIXES) or topic.endswith("/path")}
        assert reliable["/swarm/plan"] >= 1 and reliable["/world/scenario"] == 1
        recorded = {topic: contents.topic_counts.get(topic, 0) for topic in reliable}
        assert recorded == reliable
