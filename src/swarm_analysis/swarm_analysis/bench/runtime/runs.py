"""One benchmark run: the probe, then the launcher; RTF windows, CPU samples and latency collected."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarm_analysis.bench.runtime.cases import rtf_label
from swarm_analysis.bench.runtime.cpu import ChildSampler, cpu_report
from swarm_analysis.bench.runtime.probe import latency_stats
from swarm_bringup.discovery import DiscoveryServer
from swarm_bringup.launcher import die_with_parent

# ---- one run ------------------------------------------------------------------------------------

@dataclass
class RunSpec:
    """One launcher run of the benchmark."""

    name: str
    scenario: Path
    formation: Path
    n_uavs: int
    agents_per_process: int = 1
    rtfs: tuple[float, ...] = (20.0,)  # requested real-time factors, one window each (the first at start)
    window: float | None = None  # wall s per RTF after the clock starts (None: until the run ends itself)
    timeout: float | None = None  # simulated s (launcher --timeout)
    algorithm: str | None = None
    seed: int | None = None
    settings: list[str] = field(default_factory=list)  # launcher --set NODE:NAME:=VALUE
    probe_uavs: list[int] = field(default_factory=list)
    status_uavs: list[int] = field(default_factory=list)
    startup_timeout: float | None = None  # wall s for the first plan and clock (None: the monitor's 120 s)
    discovery_server: bool = False  # a Fast DDS Discovery Server for the probe and every node
    stepping: str = "lockstep"  # world_sim stepping (launcher --stepping)
    agent_topics: str = "swarm"  # topics of grouped agents (launcher --agent-topics)
    safety_filter: str = "on"  # the agents' safety filter (launcher --safety-filter)
    allow_infeasible: bool = False  # fly a plan with infeasible UAVs (launcher --allow-infeasible)

    @property
    def batched(self) -> bool:
        """Whether the agents take /swarm/states and send /swarm/commands (grouped, agent_topics swarm)."""
        return self.agents_per_process > 1 and self.agent_topics == "swarm"

    @property
    def wall_limit(self) -> float:
        """Wall s after the launcher start at which the bench stops the run whatever its state."""
        startup = self.startup_timeout or 120.0
        if self.window is not None:
            return startup + len(self.rtfs) * self.window + 90.0
        return startup + 3.0 * (self.timeout or 3600.0) / (self.rtfs[0] or 1.0) + 90.0


@dataclass(frozen=True)
class BenchActions:
    """What the bench does at one look at a run."""

    rtf: float | None = None  # the next requested real-time factor to set
    stop: bool = False  # ask the run to stop (the launcher's stop file)
    interrupt: bool = False  # the stop was not obeyed within a minute: interrupt the launcher


@dataclass
class RtfWindows:
    """When to switch the RTF and when to stop a run: one window per RTF from the clock start (wall s passed in)."""

    rtfs: tuple[float, ...]
    window: float | None  # None: no windows, the run ends itself (or at ``limit``)
    began: float  # wall s of the launcher start
    limit: float  # wall s after ``began`` at which the run is stopped anyway
    switched: int = 1  # RTFs requested so far (the first at start)
    stopped_by_bench: bool = False
    stop_sent: float = 0.0

    def step(self, now: float, started: float | None) -> BenchActions:
        """The actions at wall time ``now``; ``started``: wall s of the clock start, None before it."""
        rtf, stop = None, False
        if started is not None and self.window is not None and not self.stopped_by_bench:
            if self.switched < len(self.rtfs) and now >= started + self.switched * self.window:
                rtf = self.rtfs[self.switched]
                self.switched += 1
            elif now >= started + len(self.rtfs) * self.window:
                stop = True
        if now - self.began > self.limit and not self.stopped_by_bench:
            stop = True
        if stop:
            self.stopped_by_bench, self.stop_sent = True, now
        return BenchActions(rtf, stop, self.stopped_by_bench and now - self.stop_sent > 60.0)


def _tail(path: Path, lines: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


def launcher_command(spec: RunSpec, out: Path) -> list[str]:
    """The launcher's command line of ``spec`` (output to ``out``, stopped through ``out``/stop)."""
    command = [sys.executable, "-m", "swarm_analysis.bench.runtime", "launch", "--stop-file", str(out / "stop")]
    if spec.startup_timeout is not None:
        command += ["--startup-timeout", f"{spec.startup_timeout:g}"]
    command += ["run", str(spec.scenario), "--out", str(out), "--rtf", rtf_label(spec.rtfs[0]),
                "--agents-per-process", str(spec.agents_per_process), "--formation", str(spec.formation),
                "--stepping", spec.stepping, "--agent-topics", spec.agent_topics, "--safety-filter", spec.safety_filter]
    if spec.allow_infeasible:
        command.append("--allow-infeasible")
    if spec.timeout is not None:
        command += ["--timeout", f"{spec.timeout:g}"]
    if spec.algorithm:
        command += ["--algorithm", spec.algorithm]
    if spec.seed is not None:
        command += ["--seed", str(spec.seed)]
    for setting in spec.settings:
        command += ["--set", setting]
    return command


def _clock_started(log: Path) -> float | None:
    try:
        for line in log.read_text(errors="replace").splitlines():
            if line.startswith("clock started "):
                return float(line.split()[2])
    except (OSError, ValueError, IndexError):
        pass
    return None


def _stop(process: subprocess.Popen, first: int, grace: float) -> int:
    """Send ``first`` (SIGINT/SIGTERM), wait ``grace`` s, then kill; returns the exit code."""
    if process.poll() is None:
        process.send_signal(first)
    try:
        return process.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()


def probe_command(spec: RunSpec, out: Path) -> list[str]:
    """The probe's command line of ``spec`` (result ``out``/probe.json, RTF requests through ``out``/set_rtf)."""
    command = [sys.executable, "-m", "swarm_analysis.bench.runtime", "probe", "--out", str(out / "probe.json"),
               "--control", str(out / "set_rtf")]
    if spec.probe_uavs:
        command += ["--uavs", ",".join(map(str, spec.probe_uavs))]
    if spec.status_uavs:
        command += ["--status-uavs", ",".join(map(str, spec.status_uavs))]
    if spec.batched:
        command += ["--batched"]
    return command


def run_environment(spec: RunSpec, out: Path) -> tuple[dict[str, str], DiscoveryServer | None]:
    """The environment of the run's processes, and the Discovery Server (started) when ``spec`` asks for one."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.setdefault("ROS_DOMAIN_ID", "0")
    if not spec.discovery_server:
        return env, None
    # started here, not by the launcher, so that the probe is a client too
    server = DiscoveryServer(out / "discovery_server.log", env, die_with_parent)
    return server.client_environment(env), server


def _start(command: list[str], log_path: Path, env: dict[str, str]) -> subprocess.Popen:
    with log_path.open("w") as log:
        return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=env, preexec_fn=die_with_parent)


def start_probe(command: list[str], log_path: Path, env: dict[str, str]) -> subprocess.Popen:
    """Start the probe; return once it is ready (or has ended, or after 60 s)."""
    probe = _start(command, log_path, env)
    deadline = time.monotonic() + 60.0
    while "probe ready" not in log_path.read_text() and probe.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    return probe


def supervise(launcher: subprocess.Popen, out: Path, windows: RtfWindows) -> float | None:
    """Act on ``windows`` every 0.2 s until the launcher ends; the wall s of the clock start (None: not seen)."""
    started = None
    while launcher.poll() is None:
        time.sleep(0.2)
        now = time.monotonic()
        if started is None:
            started = _clock_started(out / "probe.log")
        actions = windows.step(now, started)
        if actions.rtf is not None:
            (out / "set_rtf").write_text(f"{actions.rtf:g}")
        if actions.stop:
            (out / "stop").touch()
        if actions.interrupt:  # the monitor did not react
            _stop(launcher, signal.SIGINT, 30.0)
    return started


def _read_json(path: Path) -> Any:
    return json.loads(path.read_text()) if path.is_file() else None


def run_failed(summary: dict[str, Any] | None, code: int, stopped_by_bench: bool) -> bool:
    """Whether a run failed: no summary, an unexpected exit code, or interrupted without the bench asking."""
    return summary is None or code not in (0, 1, 130) or (code == 130 and not stopped_by_bench)


def log_tails(out: Path) -> dict[str, Any]:
    """The last lines of the launcher's log and of the first eight node logs of a run."""
    logs = sorted((out / "logs").glob("*.log")) if (out / "logs").is_dir() else []
    return {"launcher_log_tail": _tail(out / "launcher.log"), "log_tails": {p.name: _tail(p) for p in logs[:8]}}


def run_swarm(spec: RunSpec, out: Path, *, sample_period: float = 0.5, settle: float = 2.0) -> dict[str, Any]:
    """Start the probe, then the launcher; switch RTFs / stop after the windows; collect everything."""
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("summary.json", "probe.json", "set_rtf", "stop"):
        (out / stale).unlink(missing_ok=True)
    env, server = run_environment(spec, out)
    probe = start_probe(probe_command(spec, out), out / "probe.log", env)
    command = launcher_command(spec, out)
    began = time.monotonic()
    launcher = _start(command, out / "launcher.log", env)
    watched = {probe.pid: "probe"} | ({server.process.pid: "discovery_server"} if server else {})
    sampler = ChildSampler(launcher.pid, watched, sample_period)
    sampler.start()
    windows = RtfWindows(spec.rtfs, spec.window, began, spec.wall_limit)
    try:
        started = supervise(launcher, out, windows)
        code = launcher.wait()
    finally:
        if launcher.poll() is None:
            _stop(launcher, signal.SIGINT, 60.0)
        sampler.stop()
        _stop(probe, signal.SIGTERM, 20.0)
        if server is not None:
            server.stop()
    wall = time.monotonic() - began
    summary, probe_data = _read_json(out / "summary.json"), _read_json(out / "probe.json")
    result = {"name": spec.name, "command": command, "launcher_exit_code": code,
              "discovery": "server" if server else "simple (localhost)",
              "stopped_by_bench": windows.stopped_by_bench, "total_wall_s": wall, "summary": summary,
              "startup_wall_s": (started - began) if started is not None else None,
              "probe": probe_data and {k: v for k, v in probe_data.items() if k not in ("latency_raw", "clock")},
              "cpu_whole_run": cpu_report(list(sampler.tracked.values()), None, None, sampler.machine),
              "windows": window_reports(spec, started, probe_data, sampler, settle), "out": str(out)}
    if run_failed(summary, code, windows.stopped_by_bench):
        result["error"] = log_tails(out)
    return result


def window_reports(spec: RunSpec, started: float | None, probe: dict[str, Any] | None, sampler: ChildSampler,
                   settle: float = 2.0) -> list[dict[str, Any]]:
    """RTF, CPU and latency of every RTF window (the first ``settle`` s of each skipped)."""
    if started is None or not probe or not probe.get("clock"):
        return []
    clock = np.asarray(probe["clock"], dtype=float)
    latency = [(float(w), float(v)) for values in probe.get("latency_raw", {}).values() for w, v in values]
    last_answer = max((w for w, _ in latency), default=float(clock[-1, 0]))
    reports: list[dict[str, Any]] = []
    for i, rtf in enumerate(spec.rtfs):
        t0 = started + (i * spec.window if spec.window else 0.0) + settle
        t1 = started + (i + 1) * spec.window if spec.window else last_answer
        t1 = min(t1, last_answer, float(clock[-1, 0]))
        if t1 <= t0 + 1.0:
            reports.append({"rtf_requested": rtf, "window_s": max(t1 - t0, 0.0)})
            continue
        inside = clock[(clock[:, 0] >= t0) & (clock[:, 0] <= t1)]
        achieved = None
        if len(inside) >= 2 and inside[-1, 0] > inside[0, 0]:
            achieved = float((inside[-1, 1] - inside[0, 1]) / (inside[-1, 0] - inside[0, 0]))
        cpu = cpu_report(list(sampler.tracked.values()), t0, t1, sampler.machine)
        reports.append({"rtf_requested": rtf, "rtf_achieved": achieved, "window": [t0, t1], "window_s": t1 - t0,
                        "sim_s": None if achieved is None else achieved * (t1 - t0),
                        "latency": latency_stats([v for w, v in latency if t0 <= w <= t1]), "cpu": cpu})
    return reports


