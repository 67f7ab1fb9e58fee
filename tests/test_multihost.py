"""Several hosts and network partitions: the swarm split over two network namespaces.

Topology (everything stays on this machine, inside namespaces the test creates and deletes):

    netns A ("ground"):  world_sim, planner, monitor (swarm_listener of /uavN/state)
        veth A  10.211.K.1/24
           |   (one veth pair, the only link between the namespaces)
        veth B  10.211.K.2/24
    netns B ("air"):     the 9 agents in three ``--group`` processes (on /swarm/states and
                         /swarm/commands, as ``swarm run`` groups them), a listener of
                         /uavN/state and /uavN/formation_status

Discovery across the veth (Fast DDS 2.14 of the Jazzy wheels), found by trying:

- ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (what ``swarm run --multi-host`` sets) works: the
  default Fast DDS multicast discovery (239.255.0.1) goes out on the veth; no multicast route is
  needed because Fast DDS binds its sockets per interface. This test uses it.
- ``LOCALHOST`` alone does not cross the veth (each namespace has its own lo);
  ``LOCALHOST`` + ``ROS_STATIC_PEERS=<peer veth address>`` also works; ``OFF`` + static peers
  does not.
- Fast DDS only takes interfaces that are RUNNING when a participant is created and never
  rescans them. A fresh veth gets its carrier asynchronously (~1 s after ``link set up`` on a
  loaded machine); a participant created in that window announces only 127.0.0.1 and is never
  reachable from the other namespace (seen: the B listener never got a state while the agents
  did). So the fixture waits for both ends to be RUNNING, and the link is only taken down after
  every process is up and talking.
- ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: no shared-memory transport, so the veth is the only path
  between the namespaces (Fast DDS picks SHM for peers whose GUID says "same host", and that host
  id is derived from the interface addresses seen at creation). Inside a namespace UDP still works
  while the veth is down: Fast DDS sends to its own addresses over 127.0.0.1.

Partition: once the swarm is flying, veth B is set down (``ip -n B link set ... down``). The
agents then get no own state, so after ``state_timeout`` (2 wall s) each one holds: it stops
commanding and publishes a FormationStatus with mode MODE_HOLDING, which the listener in B sees
(the B listener also sees no UAV state while the link is down). The link comes back after a few
seconds; the agents resume, and every UAV must arrive (UavState.mode MODE_ARRIVED, seen by the
monitor in A) after the link returned, none collided. (While the link is down the world's clock
advances far slower than its real-time factor: its publications to the unreachable agents block
in Fast DDS' UDP sends. The test only requires that the world keeps running; the printed line
reports the rate.)

Skipped with the reason when network namespaces cannot be made (not root, no ``ip``, or
``ip netns add`` / veth creation failing, e.g. in an unprivileged container).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from conftest import HELPERS, REPO
from process_tools import JsonLines, die_with_parent, stop_process_groups
from run_processes import command, describe, specs

pytestmark = [pytest.mark.slow, pytest.mark.ros]

UAVS = list(range(9))
MODE_FLYING, MODE_HOLDING, MODE_ARRIVED, MODE_COLLIDED = 1, 2, 3, 4
REAL_TIME_FACTOR = 30.0
PARTITION_AT_SIM_TIME = 60.0  # s simulated: the swarm is flying, far from its goals
PARTITION_MIN = 4.0  # wall s the link stays down at least (state_timeout is 2 s, watchdog 0.5 s)
PARTITION_MAX = 15.0  # wall s the link stays down at most while waiting for every agent to hold
STARTUP_TIMEOUT = 60.0  # wall s until the swarm flies
MISSION_TIMEOUT = 60.0  # wall s after the link returned until every UAV arrived
SCENARIO = REPO / "config" / "scenario1.yaml"


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True, timeout=15)


def _running(namespace: str, veth: str) -> bool:
    link = subprocess.run(["ip", "-n", namespace, "-o", "link", "show", "dev", veth], capture_output=True, text=True,
                          timeout=15).stdout
    return "state UP" in link and "NO-CARRIER" not in link


def _wait_running(namespace: str, veth: str, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not _running(namespace, veth):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


@dataclass
class Netns:
    """Two namespaces joined by one veth pair, and the processes started in them."""

    a: str
    b: str
    veth_a: str
    veth_b: str
    addr_a: str
    addr_b: str
    log_dir: Path
    env: dict[str, str]
    processes: dict[str, subprocess.Popen] = field(default_factory=dict)

    def start(self, name: str, namespace: str, command: list[str], *, json_out: bool = False) -> subprocess.Popen:
        log = (self.log_dir / f"{name}.log").open("w")
        process = subprocess.Popen(["ip", "netns", "exec", namespace, *command], cwd=REPO, env=self.env,
                                   stdout=subprocess.PIPE if json_out else log, stderr=log,
                                   stdin=subprocess.DEVNULL, text=True, start_new_session=True,
                                   preexec_fn=die_with_parent)
        log.close()
        self.processes[name] = process
        return process

    def log(self, name: str, lines: int = 20) -> str:
        path = self.log_dir / f"{name}.log"
        text = path.read_text(errors="replace") if path.exists() else ""
        return f"--- {name} (exit {self.processes[name].poll()}):\n" + "\n".join(text.splitlines()[-lines:])

    def logs(self) -> str:
        return "\n".join(self.log(name) for name in self.processes)

    def crashed(self) -> list[str]:
        return [name for name, p in self.processes.items() if p.poll() is not None]

    def stop_all(self) -> None:
        stop_process_groups(self.processes.values())


@pytest.fixture
def netns(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root (ip netns add)")
    if shutil.which("ip") is None:
        pytest.skip("the ip tool (iproute2) is not installed")
    tag = f"{os.getpid() % 100000}"
    octet = os.getpid() % 250 + 1
    names = Netns(a=f"swarmA{tag}", b=f"swarmB{tag}", veth_a=f"swva{tag}", veth_b=f"swvb{tag}",
                  addr_a=f"10.211.{octet}.1", addr_b=f"10.211.{octet}.2", log_dir=tmp_path / "logs", env={})
    names.log_dir.mkdir()
    created: list[str] = []
    try:
        try:
            for namespace in (names.a, names.b):
                _ip("netns", "add", namespace)
                created.append(namespace)
            _ip("link", "add", names.veth_a, "netns", names.a, "type", "veth", "peer", "name", names.veth_b,
                "netns", names.b)
            for namespace, veth, address in ((names.a, names.veth_a, names.addr_a),
                                             (names.b, names.veth_b, names.addr_b)):
                _ip("-n", namespace, "addr", "add", f"{address}/24", "dev", veth)
                _ip("-n", namespace, "link", "set", "lo", "up")
                _ip("-n", namespace, "link", "set", veth, "up")
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as error:
            detail = getattr(error, "stderr", "") or error
            pytest.skip(f"cannot create network namespaces / veth pair: {str(detail).strip()}")
        # Fast DDS only uses interfaces that are RUNNING when a participant is created, and a veth
        # gets its carrier asynchronously (up to ~1 s later): wait for it on both ends.
        for namespace, veth in ((names.a, names.veth_a), (names.b, names.veth_b)):
            if not _wait_running(namespace, veth, timeout=10.0):
                pytest.skip(f"veth {veth} in {namespace} never got a carrier (operstate UP)")
        env = dict(os.environ)
        env.pop("ROS_STATIC_PEERS", None)
        env.update({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
                    "PYTHONUNBUFFERED": "1"})
        names.env = env
        yield names
    finally:
        names.stop_all()
        for namespace in created:  # deleting a namespace also deletes its end of the veth pair
            subprocess.run(["ip", "netns", "delete", namespace], capture_output=True, timeout=15)


def _modes(line: dict | None, kind: str = "states") -> dict[int, int]:
    return {int(k): v for k, v in (line or {}).get(kind, {}).get("mode", {}).items()}


def _counts(line: dict | None, kind: str = "states") -> dict[int, int]:
    return {int(k): v for k, v in (line or {}).get(kind, {}).get("count", {}).items()}


def _brief(line: dict | None) -> str:
    if line is None:
        return "nothing yet"
    return (f"sim {line['states']['stamp']:.1f} s, state counts {_counts(line)}, state modes {_modes(line)}, "
            f"status modes {_modes(line, 'status')}, publishers known {line.get('publishers')}")


def _wait(condition, timeout: float, netns: Netns, what: str, *streams: JsonLines) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        crashed = netns.crashed()
        seen = "".join(f"\nlistener: {_brief(stream.latest())}" for stream in streams)
        assert not crashed, f"{crashed} exited while waiting for {what}{seen}\n{netns.logs()}"
        assert time.monotonic() < deadline, f"timed out ({timeout:.0f} s) waiting for {what}{seen}\n{netns.logs()}"
        time.sleep(0.2)


def test_agents_hold_during_a_partition_and_the_mission_completes_after_it(netns):
    """World + planner in A, the agents in B; mid-flight the link goes down: B hears no state,
    every agent reports MODE_HOLDING; after the link is back every UAV arrives, none collided."""
    began = time.monotonic()
    python = sys.executable
    listener = [python, str(HELPERS / "swarm_listener.py"), "--states", "0-8", "--period", "0.25"]
    ground = JsonLines(netns.start("monitor_A", netns.a, listener, json_out=True))
    air = JsonLines(netns.start("listener_B", netns.b, [*listener, "--status", "0-8"], json_out=True))
    description = describe(SCENARIO, netns.log_dir / "run", "--rtf", f"{REAL_TIME_FACTOR:g}", "--model",
                           "double_integrator", "--control-period", "0.4", "--algorithm", "straight",
                           "--agents-per-process", "3", "--multi-host",  # lockstep, CI-fast period
                           "--set", 'world_sim:start_after_subscribers:=[""]')  # (the listener is the monitor)
    for name, spec in specs(description, monitor=False).items():
        assert spec.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == netns.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
        netns.start(name, netns.b if spec.stop_group == "agent" else netns.a, command(spec))

    # 1. The swarm flies: the world (A) is past PARTITION_AT_SIM_TIME, B hears states and every
    #    agent's (non-holding) status, nobody arrived yet.
    def flying() -> bool:
        a, b = ground.latest(), air.latest()
        return (a is not None and b is not None and a["states"]["stamp"] >= PARTITION_AT_SIM_TIME
                and set(_modes(a)) == set(UAVS) and set(_modes(a).values()) == {MODE_FLYING}
                and set(_counts(b)) == set(UAVS)
                and set(_modes(b, "status")) == set(UAVS) and MODE_HOLDING not in _modes(b, "status").values())

    _wait(flying, STARTUP_TIMEOUT, netns, f"the swarm to fly (sim time >= {PARTITION_AT_SIM_TIME} s)",
          ground, air)
    startup = time.monotonic() - began

    # 2. Partition: B's end of the link goes down until every agent holds (PARTITION_MIN..MAX s).
    _ip("-n", netns.b, "link", "set", netns.veth_b, "down")
    down_at = time.monotonic()
    ground_at_down = ground.latest()

    def all_holding_since_down() -> bool:
        holding = [line for line in air.history() if line["wall"] > down_at
                   and set(_modes(line, "status").items()) >= {(i, MODE_HOLDING) for i in UAVS}]
        return bool(holding) and time.monotonic() - down_at >= PARTITION_MIN

    try:
        deadline = down_at + PARTITION_MAX
        while not all_holding_since_down() and time.monotonic() < deadline and not netns.crashed():
            time.sleep(0.2)
    finally:
        _ip("-n", netns.b, "link", "set", netns.veth_b, "up")
    up_at = time.monotonic()
    ground_at_up = ground.latest()
    air_during = [line for line in air.history() if down_at + 1.0 <= line["wall"] <= up_at]
    assert not netns.crashed(), f"{netns.crashed()} exited during the partition\n{netns.logs()}"
    assert air_during, "the B listener printed nothing during the partition"

    # While the link was down B heard no UAV state (the partition is real), every agent held ...
    heard = {i: _counts(air_during[-1]).get(i, 0) - _counts(air_during[0]).get(i, 0) for i in UAVS}
    assert not any(heard.values()), f"states crossed the downed link: {heard}"
    holding = {i for i in UAVS if any(_modes(line, "status").get(i) == MODE_HOLDING for line in air_during)}
    agent_logs = "\n".join(netns.log(name, 200) for name in netns.processes if name.startswith("agents"))
    assert holding == set(UAVS), (
        f"agents that reported MODE_HOLDING during the {up_at - down_at:.1f} s partition: {sorted(holding)}; "
        f"holding warnings in the agent logs: {agent_logs.count('no own state: holding')}\n{agent_logs}")
    # ... while the world (same namespace as the monitor) kept running, and nobody arrived yet.
    assert ground_at_up["states"]["stamp"] > ground_at_down["states"]["stamp"]
    assert MODE_ARRIVED not in _modes(ground_at_up).values(), "a UAV arrived before the link came back"

    # 3. The link is back: the agents resume and every UAV arrives.
    def all_arrived() -> bool:
        return set(_modes(ground.latest()).values()) <= {MODE_ARRIVED, MODE_COLLIDED} \
            and len(_modes(ground.latest())) == len(UAVS)

    _wait(all_arrived, MISSION_TIMEOUT, netns, "every UAV to arrive after the link came back", ground, air)
    time.sleep(1.0)  # let the agents' last statuses reach the B listener
    final_ground, final_air = ground.latest(), air.latest()
    assert _modes(final_ground) == {i: MODE_ARRIVED for i in UAVS}, _modes(final_ground)
    assert not any(MODE_COLLIDED in modes for modes in final_ground["states"]["modes_seen"].values())
    resumed = {i for i in UAVS if _counts(final_air).get(i, 0) > _counts(air_during[-1]).get(i, 0)}
    assert resumed == set(UAVS), f"B heard states again after the partition only for {sorted(resumed)}"
    assert all(_modes(final_air, "status").get(i) in (MODE_FLYING, MODE_ARRIVED) for i in UAVS), \
        _modes(final_air, "status")
    total = time.monotonic() - began
    partition_sim = ground_at_up["states"]["stamp"] - ground_at_down["states"]["stamp"]
    print(f"multihost: start-up {startup:.1f} s, partition {up_at - down_at:.1f} s wall / {partition_sim:.1f} s sim "
          f"(world at {partition_sim / (up_at - down_at):.1f}x during it, {REAL_TIME_FACTOR:.0f}x requested), "
          f"{agent_logs.count('no own state: holding')} holding warnings in the agent logs, "
          f"mission done {total:.1f} s after start")
