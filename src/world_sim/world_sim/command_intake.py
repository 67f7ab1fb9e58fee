"""The agents' acceleration commands as the world takes them: checked, counted, held for the step.

A command answers the states of one stamp (integer ns). Dropped, counted and warned about (at
most one warning per kind every ``warn_period`` wall seconds): a batch whose ids and accelerations
differ in number, a command for an unknown UAV, a non-finite one, and in lockstep one stamped
ahead of the world's current instant. In lockstep a taken command is held until the next step
(so that start-up heartbeats still show the initial state); in free mode it applies at once.

Pure (no ROS): the node decodes AccelStamped / SwarmCommand into plain values.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

Acceleration = Sequence[float]


class CommandIntake:
    """The commands for the UAVs ``ids`` (see the module docstring); wall times in seconds."""

    def __init__(self, ids: Sequence[int], *, lockstep: bool, warn_period: float = 5.0) -> None:
        self.ids = [int(uav_id) for uav_id in ids]
        self.index_of = {uav_id: index for index, uav_id in enumerate(self.ids)}
        self.lockstep = lockstep
        self.warn_period = warn_period
        self.commands = np.zeros((len(self.ids), 3))  # lockstep: applied at the next step
        self.received = np.zeros(len(self.ids), dtype=bool)
        self.commanded: set[int] = set()  # UAV indices that have sent a command taken
        self.unknown_commands = self.malformed_batches = self.future_commands = self.non_finite_commands = 0
        self.warnings: list[str] = []  # due warnings, for the node to log and clear
        self._last_warned: dict[str, float] = {}

    @property
    def all_commanded(self) -> bool:
        """Every UAV has sent a command that was taken."""
        return len(self.commanded) == len(self.ids)

    def _warn(self, kind: str, wall: float, message: str) -> None:
        last = self._last_warned.get(kind)
        if last is None or wall - last >= self.warn_period:
            self._last_warned[kind] = wall
            self.warnings.append(message)

    def batch(self, stamp_ns: int, uav_ids: Sequence[int], accelerations: Sequence[Acceleration],
              current_ns: int, wall: float) -> list[tuple[int, NDArray[np.float64]]] | None:
        """Several agents' commands of one stamp (an agent process's batch); the taken ones as
        (UAV index, acceleration); None: the whole batch is malformed and dropped."""
        if len(uav_ids) != len(accelerations):
            self.malformed_batches += 1
            self._warn("malformed", wall, f"dropped a swarm command with {len(uav_ids)} ids and {len(accelerations)} "
                                          f"accelerations ({self.malformed_batches} so far)")
            return None
        taken = []
        for uav_id, acceleration in zip(uav_ids, accelerations, strict=True):
            index = self.index_of.get(int(uav_id))
            if index is None:
                self.unknown_commands += 1
                self._warn("unknown", wall, f"dropped a command for unknown UAV {uav_id} "
                                            f"({self.unknown_commands} so far)")
                continue
            command = self.take(index, stamp_ns, acceleration, current_ns, wall)
            if command is not None:
                taken.append((index, command))
        return taken

    def take(self, index: int, stamp_ns: int, acceleration: Acceleration, current_ns: int,
             wall: float) -> NDArray[np.float64] | None:
        """One UAV's command answering the states of ``stamp_ns`` while the world is at ``current_ns``:
        the acceleration taken (held for the next step in lockstep), or None (dropped)."""
        command = np.array(acceleration)
        if not np.all(np.isfinite(command)):
            self.non_finite_commands += 1
            self._warn("non-finite", wall, f"dropped non-finite command for UAV {self.ids[index]}")
            return None
        if self.lockstep and stamp_ns > current_ns:
            self.future_commands += 1
            self._warn("future", wall, f"dropped a command for UAV {self.ids[index]} stamped ahead of the world "
                                       f"({self.future_commands} so far)")
            return None
        self.commanded.add(index)
        if self.lockstep:
            self.commands[index] = command
            self.received[index] = True
        return command

    def pop_received(self) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Lockstep, at a step: which UAVs answered and their commands; the next step starts empty."""
        received = self.received.copy()
        self.received[:] = False
        return received, self.commands

    def pop_warnings(self) -> list[str]:
        """The warnings due since the last call."""
        warnings, self.warnings = self.warnings, []
        return warnings
