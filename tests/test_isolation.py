"""Runs on different ROS_DOMAIN_IDs on one machine do not see each other, and the launcher runs
on the caller's ROS_DOMAIN_ID.

Every publisher here tags its /uav0/state samples with a per-run content tag
(``header.frame_id = "tag-<tag>"``, see ros_helpers/tagged_state_publisher.py), and each
listener (ros_helpers/swarm_listener.py) reports which tags it received on which topic, so a
listener can tell its own domain's traffic from any other.

When the test runs as root with ``ip netns`` available, all processes run inside a private
network namespace with only lo: nothing else on the machine (other test sessions, a user's live
swarm on the same domain ids) can reach them, so "receives only its own domain's messages" is
exact. Otherwise they run in the caller's namespace with localhost-only discovery (conftest),
where a foreign process on the same domain id could still show up; the tags are per run, so the
cross-domain assertions stay exact, only the "nothing else" ones could then be disturbed.

Two concurrent full launcher runs would be 22 processes on a 2-core machine, so the launcher test
runs one short swarm run on domain D2 next to a tagged publisher on D1.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field

import pytest
from conftest import HELPERS, REPO
from process_tools import JsonLines, die_with_parent, stop_process_groups

UAVS = list(range(9))


def other_domain(domain: int, offset: int) -> int:
    """A domain id in [30, 99] other than ``domain`` (the conftest range, away from 0)."""
    return 30 + (domain - 30 + offset) % 70


@pytest.fixture
def sandbox():
    """Command prefix running a process in a private network namespace (only lo), or [] if that
    cannot be made; the processes started through ``sandbox.start`` are stopped at the end."""

    @dataclass
    class Sandbox:
        prefix: list[str] = field(default_factory=list)
        name: str | None = None
        processes: list[subprocess.Popen] = field(default_factory=list)

        def start(self, command: list[str], env: dict[str, str], **kwargs) -> subprocess.Popen:
            process = subprocess.Popen([*self.prefix, *command], cwd=REPO, env=env, stdin=subprocess.DEVNULL,
                                       start_new_session=True, preexec_fn=die_with_parent, text=True, **kwargs)
            self.processes.append(process)
            return process

    box = Sandbox()
    if os.geteuid() == 0 and shutil.which("ip"):
        name = f"swarmiso{os.getpid()}"
        made = subprocess.run(["ip", "netns", "add", name], capture_output=True, timeout=15)
        if made.returncode == 0:
            box.name = name
            subprocess.run(["ip", "-n", name, "link", "set", "lo", "up"], check=True, capture_output=True, timeout=15)
            box.prefix = ["ip", "netns", "exec", name]
    try:
        yield box
    finally:
        stop_process_groups(box.processes)
        if box.name:
            subprocess.run(["ip", "netns", "delete", box.name], capture_output=True, timeout=15)


def _env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("ROS_STATIC_PEERS", None)
    env.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"})
    return env


def _listener(sandbox, domain: int, states: str = "0") -> JsonLines:
    command = [sys.executable, str(HELPERS / "swarm_listener.py"), "--states", states, "--period", "0.25"]
    return JsonLines(sandbox.start(command, _env(domain), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL))


def _publisher(sandbox, domain: int, tag: int) -> subprocess.Popen:
    command = [sys.executable, str(HELPERS / "tagged_state_publisher.py"), str(tag)]
    return sandbox.start(command, _env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _frames(listener: JsonLines) -> dict[str, list[str]]:
    return (listener.latest() or {}).get("states", {}).get("frames", {})


def _wait_for(condition, timeout: float, what: str, processes=()) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        dead = [p.args for p in processes if p.poll() is not None]
        assert not dead, f"exited while waiting for {what}: {dead}"
        assert time.monotonic() < deadline, f"timed out ({timeout:.0f} s) waiting for {what}"
        time.sleep(0.2)


@pytest.mark.ros
def test_two_domains_do_not_see_each_others_topics(sandbox):
    """Two publishers of /uav0/state on D1 and D2 at once: each domain's listener receives only
    its own domain's samples, and a listener on a third domain receives nothing."""
    d1 = int(os.environ["ROS_DOMAIN_ID"])
    d2, d3 = other_domain(d1, 35), other_domain(d1, 17)
    tags = {d1: d1 * 10**7 + os.getpid(), d2: d2 * 10**7 + os.getpid()}
    listeners = {d: _listener(sandbox, d) for d in (d1, d2, d3)}
    publishers = [_publisher(sandbox, d, tag) for d, tag in tags.items()]

    def both_heard() -> bool:
        return all(f"tag-{tags[d]}" in _frames(listeners[d]).get("0", []) for d in (d1, d2))

    _wait_for(both_heard, 30.0, "each listener to hear its own domain's publisher", publishers)
    time.sleep(3.0)  # both publishers keep going: time for any leak to show
    stop_process_groups(sandbox.processes)
    for listener in listeners.values():
        listener.join(5)
    for domain in (d1, d2):
        final = listeners[domain].latest()
        assert final["states"]["frames"] == {"0": [f"tag-{tags[domain]}"]}, (
            f"listener on domain {domain} (sandboxed: {bool(sandbox.name)}) received {final['states']['frames']}; "
            f"tags: {tags}")
        assert final["states"]["count"]["0"] >= 20
    assert listeners[d3].latest()["states"]["count"] == {}, listeners[d3].latest()["states"]


def test_launcher_discovery_environment_keeps_the_callers_domain(monkeypatch):
    """The environment the launcher gives its processes: the caller's ROS_DOMAIN_ID (0 if unset)."""
    from swarm_bringup.discovery import discovery_environment

    monkeypatch.setenv("ROS_DOMAIN_ID", "57")
    env = discovery_environment(False)
    assert (env["ROS_DOMAIN_ID"], env["ROS_AUTOMATIC_DISCOVERY_RANGE"]) == ("57", "LOCALHOST")
    assert discovery_environment(True)["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    monkeypatch.delenv("ROS_DOMAIN_ID")
    assert discovery_environment(False)["ROS_DOMAIN_ID"] == "0"


@pytest.mark.ros
@pytest.mark.slow
def test_launcher_runs_the_swarm_on_the_callers_domain(sandbox, tmp_path):
    """``launcher run`` with ROS_DOMAIN_ID=D2 prints D2, its world's states appear on D2 (all nine
    UAV topics) and never on D1, where a tagged publisher runs at the same time; the summary
    records D2. (``--timeout 60`` simulated s ends the run early, through the launcher's own
    timeout path: exit code 1, a "timeout" stop reason; at 10x that is 6 s wall, enough for the
    listener's discovery — at 40x the 1.5 s run could end before the listener saw it.)"""
    d1 = int(os.environ["ROS_DOMAIN_ID"])
    d2 = other_domain(d1, 35)
    tag = d1 * 10**7 + os.getpid()
    on_d1, on_d2 = _listener(sandbox, d1, "0-8"), _listener(sandbox, d2, "0-8")
    publisher = _publisher(sandbox, d1, tag)
    launcher = sandbox.start(
        [sys.executable, "-m", "swarm_bringup.launcher", "run", "config/scenario1.yaml", "--algorithm", "straight",
         "--model", "double_integrator", "--rtf", "10", "--timeout", "60", "--agents-per-process", "9",  # 6 s wall
         "--out", str(tmp_path / "run")],
        _env(d2), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    launcher_out = JsonLines(launcher)
    try:
        launcher.wait(timeout=90)
    except subprocess.TimeoutExpired:
        pass
    launcher_out.join(5)
    output = launcher_out.output()
    assert launcher.returncode is not None, f"the launcher did not finish within 90 s:\n{output[-3000:]}"
    assert publisher.poll() is None, "the tagged publisher on D1 died"
    stop_process_groups(sandbox.processes)
    on_d1.join(5)
    on_d2.join(5)
    frames_d1, frames_d2 = on_d1.latest()["states"]["frames"], on_d2.latest()["states"]["frames"]
    assert frames_d1 == {"0": [f"tag-{tag}"]}, f"D1 listener received {frames_d1} (sandboxed: {bool(sandbox.name)})"
    assert frames_d2 == {str(i): ["world"] for i in UAVS}, f"D2 listener received {frames_d2}\n{output[-3000:]}"
    assert on_d2.latest()["states"]["ids"] == {str(i): [i] for i in UAVS}
    assert f"on ROS_DOMAIN_ID={d2} " in output, output[-3000:]
    if shutil.which("ros2"):  # the watch hint fits the install
        assert f"`ROS_DOMAIN_ID={d2} ros2 topic echo /uav0/state`" in output
    else:
        assert "no ros2 CLI on this install: watch live with --foxglove" in output
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["ros_domain_id"] == str(d2)
    assert launcher.returncode == 1 and "timeout" in summary["stop_reason"], output[-3000:]


def test_an_observer_thread_yields_the_cpu_and_never_raises_its_priority():
    """swarm_node.lifecycle.yield_to_control_loop: the calling thread only (Linux niceness is per thread)."""
    import threading

    from swarm_node import lifecycle

    if not sys.platform.startswith("linux"):
        pytest.skip("per-thread niceness is Linux's")
    seen = {}

    def observer(name: str, start: int) -> None:
        me = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, me, start)
        lifecycle.yield_to_control_loop(5)
        seen[name] = os.getpriority(os.PRIO_PROCESS, me)

    main_before = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())  # (a thread starts with it)
    nicer = min(max(main_before, 5) + 3, 19)
    for name, start in (("as started", main_before), ("already nicer", nicer)):
        thread = threading.Thread(target=observer, args=(name, start))
        thread.start()
        thread.join()
    assert seen == {"as started": max(main_before, 5), "already nicer": nicer}
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == main_before  # other threads keep theirs
