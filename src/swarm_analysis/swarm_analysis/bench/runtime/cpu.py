"""CPU sampling of the launcher's children from /proc: core share per process kind over a window."""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


# ---- CPU sampling of the launcher's children ------------------------------------------------------

def _read_stat(pid: int) -> tuple[int, float] | None:
    """(ppid, utime + stime in s) of a process, or None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    rest = text[text.rfind(")") + 2:].split()
    return int(rest[1]), (int(rest[11]) + int(rest[12])) / CLOCK_TICKS


def _role(pid: int) -> tuple[str, int]:
    """(role, agents in the process) from the command line."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
    except OSError:
        return "unknown", 0
    joined = " ".join(argv)
    if "uav_agent.agent_node" in joined:
        if "--group" in argv:
            return "agent", len(argv[argv.index("--group") + 1].split(","))
        return "agent", 1
    for module, role in (("world_sim.world_node", "world_sim"), ("planner_node", "planner"),
                         ("recorder_node", "recorder")):
        if module in joined:
            return role, 0
    return "other", 0


@dataclass
class Tracked:
    pid: int
    role: str
    agents: int
    samples: list[tuple[float, float]] = field(default_factory=list)

    def cpu_at(self, t: float) -> float:
        times = [s[0] for s in self.samples]
        return float(np.interp(t, times, [s[1] for s in self.samples]))

    def window(self, t0: float, t1: float) -> tuple[float, float]:
        """(CPU s, wall s) inside [t0, t1] ∩ the sampled lifetime."""
        if not self.samples:
            return 0.0, 0.0
        a, b = max(t0, self.samples[0][0]), min(t1, self.samples[-1][0])
        if b <= a:
            return 0.0, 0.0
        return self.cpu_at(b) - self.cpu_at(a), b - a


class ChildSampler(threading.Thread):
    """Samples utime+stime of the children of ``parent`` (and of ``extra`` pids) every ``period`` s."""

    def __init__(self, parent: int, extra: dict[int, str], period: float) -> None:
        super().__init__(daemon=True)
        self.parent, self.period = parent, period
        self.tracked: dict[int, Tracked] = {pid: Tracked(pid, role, 0) for pid, role in extra.items()}
        self.tracked[parent] = Tracked(parent, "launcher", 0)
        self.machine: list[tuple[float, float, float]] = []  # (t, busy jiffies, all jiffies) of /proc/stat
        self.halt = threading.Event()

    def sample(self) -> None:
        now = time.monotonic()
        try:
            fields = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
            self.machine.append((now, float(sum(fields) - fields[3] - fields[4]), float(sum(fields))))
        except (OSError, ValueError, IndexError):
            pass
        for pid, entry in list(self.tracked.items()):
            stat = _read_stat(pid)
            if stat is not None:
                entry.samples.append((now, stat[1]))
                if entry.role == "other":  # first seen between fork and exec: look again
                    entry.role, entry.agents = _role(pid)
        for name in os.listdir("/proc"):
            if not name.isdigit() or int(name) in self.tracked:
                continue
            stat = _read_stat(int(name))
            if stat is not None and stat[0] == self.parent:
                role, agents = _role(int(name))
                self.tracked[int(name)] = Tracked(int(name), role, agents, [(now, stat[1])])

    def run(self) -> None:
        while not self.halt.wait(self.period):
            self.sample()

    def stop(self) -> None:
        self.halt.set()
        self.join(timeout=5.0)


def machine_busy(samples: list[tuple[float, float, float]], t0: float, t1: float) -> float | None:
    """Busy cores of the whole machine (all processes, from /proc/stat) averaged over [t0, t1]."""
    inside = [s for s in samples if t0 <= s[0] <= t1] or samples[-2:]
    if len(inside) < 2 or inside[-1][2] <= inside[0][2]:
        return None
    return (inside[-1][1] - inside[0][1]) / (inside[-1][2] - inside[0][2]) * (os.cpu_count() or 1)


def cpu_report(tracked: list[Tracked], t0: float | None, t1: float | None,
               machine: list[tuple[float, float, float]] = ()) -> dict[str, Any]:
    """CPU share of one core per role inside the window; per agent for the agent processes."""
    if t0 is None or t1 is None or t1 <= t0:
        starts = [e.samples[0][0] for e in tracked if e.samples]
        ends = [e.samples[-1][0] for e in tracked if e.samples]
        if not starts:
            return {"window_s": 0.0}
        t0, t1 = min(starts), max(ends)
    processes, per_agent = [], []
    roles: dict[str, float] = {}
    for entry in tracked:
        cpu, wall = entry.window(t0, t1)
        share = cpu / wall if wall > 0 else None
        processes.append({"pid": entry.pid, "role": entry.role, "agents": entry.agents, "window_cpu_s": cpu,
                          "window_wall_s": wall, "core_share": share,
                          "lifetime_cpu_s": entry.samples[-1][1] if entry.samples else None})
        if share is not None:
            roles[entry.role] = roles.get(entry.role, 0.0) + share
        if entry.role == "agent" and entry.agents and share is not None:
            per_agent += [share / entry.agents] * entry.agents
    busy = machine_busy(list(machine), t0, t1)
    return {"window_s": t1 - t0, "processes": processes, "core_share_by_role": roles,
            "core_share_total": float(sum(roles.values())), "machine_busy_cores": busy,
            "others_busy_cores": None if busy is None else max(busy - float(sum(roles.values())), 0.0),
            "agent_core_share_mean": float(np.mean(per_agent)) if per_agent else None,
            "agent_core_share_max": float(np.max(per_agent)) if per_agent else None,
            "agent_processes": sum(1 for e in tracked if e.role == "agent")}


