"""When the batched answers of a process's agents go out (``command_output: swarm_commands``; pure, no clock).

Each agent of the process reports every own-state stamp it has answered, with its command (None
when it has none: arrived, no plan yet) and its formation status if one is due. The batch of a
stamp is complete, and goes out as one command message and one status message, once every member
has answered that stamp or a later one; a member's answer for another stamp first sends the
pending, incomplete batch; :meth:`BatchCompletion.stale` sends one that has waited longer than a
timeout for its missing members. A repeated stamp (the world asks again) makes a new batch.

uav_agent.agent_io.CommandBatch publishes what this class hands out. Stamps: integer nanoseconds
(plus the stamp as the caller keeps it, for the message header); wall times: seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Generic, TypeVar

Stamp = TypeVar("Stamp")  # a stamp as the caller keeps it (builtin_interfaces/Time)
Status = TypeVar("Status")  # a formation status as the caller keeps it (swarm_msgs/FormationStatus)

Acceleration = tuple[float, float, float]


@dataclass
class Batch(Generic[Stamp, Status]):
    """The answers of one stamp to send: commands by UAV id (in answer order) and the statuses due."""

    stamp: Stamp | None
    commands: dict[int, Acceleration]
    statuses: list[Status]


@dataclass
class BatchCompletion(Generic[Stamp, Status]):
    """The pending batch of one process's agents (see the module docstring)."""

    members: dict[int, int] = field(default_factory=dict)  # uav_id -> newest stamp answered, ns
    stamp: Stamp | None = None
    stamp_ns: int = -1
    since: float = 0.0  # wall s when the pending batch's first answer came
    commands: dict[int, Acceleration] = field(default_factory=dict)
    statuses: list[Status] = field(default_factory=list)

    def join(self, uav_id: int) -> None:
        """``uav_id``'s agent answers through this batch."""
        self.members[uav_id] = -1

    def answer(self, uav_id: int, stamp_ns: int, stamp: Stamp, acceleration: Acceleration | None,
               status: Status | None, wall: float) -> list[Batch[Stamp, Status]]:
        """``uav_id`` answered the state of ``stamp_ns`` at wall time ``wall``; the batches to send now, in order."""
        ready = []
        if stamp_ns != self.stamp_ns:
            ready.append(self.flush())
            self.stamp, self.stamp_ns, self.since = stamp, stamp_ns, wall
        self.members[uav_id] = max(self.members[uav_id], stamp_ns)
        if acceleration is not None:
            self.commands[uav_id] = acceleration
        if status is not None:
            self.statuses.append(status)
        if min(self.members.values()) >= stamp_ns:
            ready.append(self.flush())
        return [batch for batch in ready if batch is not None]

    def flush(self) -> Batch[Stamp, Status] | None:
        """The pending answers as a batch to send now (None if there are none); the pending batch is emptied."""
        batch = Batch(self.stamp, self.commands, self.statuses) if self.commands or self.statuses else None
        self.commands, self.statuses = {}, []
        return batch

    def stale(self, timeout: float, wall: float) -> Batch[Stamp, Status] | None:
        """The pending batch if it has waited more than ``timeout`` wall s for its missing members (sent as it is)."""
        if (self.commands or self.statuses) and wall - self.since > timeout:
            return self.flush()
        return None
