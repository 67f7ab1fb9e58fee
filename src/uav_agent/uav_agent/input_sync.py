"""When one agent answers its own states: the input synchronization of the agent node (pure, no clock).

The command for stamp t uses only messages stamped at or before t, whatever order they arrived
in. An own state waits until its inputs are complete: the plan it names is there (plan id -1:
none yet) and, with ``wait_for_neighbours``, a state stamped t or later has arrived from every
input UAV (graph neighbours, and the leader for a follower). ``sync_timeout`` wall seconds after
it arrived it is answered with what has arrived (counted in ``sync_timeouts``). A later arrival
replaces a waiting own state (that one is answered); an own state stamped at or before the last
commanded stamp is not answered again, except the same stamp (the world's start-up heartbeat asks
again): the last command is repeated.

With no own state for ``state_timeout`` wall seconds (the world gone) the agent holds until it
answers a state again. Formation statuses are due every ``status_period`` simulated seconds; the
period starts with the first state answered with a command or as arrived.

The node feeds it the stamps of its inputs and the wall time (it reads the clock, this class does
not) and acts on its answers. Stamps are integer nanoseconds, compared exactly; wall times are
seconds; simulated times seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Generic, TypeVar

Sample = TypeVar("Sample")  # an own state as the node keeps it (uav_agent.agent_io.StateSample)
Command = TypeVar("Command")  # what the node needs to send the last command again


class OwnState(Enum):
    """What to do with an own state just fed to :meth:`InputSync.own_state`."""

    WAITING = "waiting"  # it waits for its inputs: ask :meth:`InputSync.due`
    REPEAT = "repeat"  # the last commanded stamp again: send :attr:`InputSync.last_command` again
    OLD = "old"  # older than the last command: ignore it


@dataclass
class InputSync(Generic[Sample, Command]):
    """The input synchronization of one agent (see the module docstring); wall times in s, stamps in ns."""

    input_ids: tuple[int, ...]
    plan_known: Callable[[int], bool]  # whether the plan of this id has arrived
    wait_for_neighbours: bool = True
    sync_timeout: float = 1.0
    state_timeout: float = 2.0
    status_period: float = 0.5
    holding: bool = field(default=True, init=False)  # no state answered yet, or none for state_timeout
    sync_timeouts: int = field(default=0, init=False)  # own states answered without every input
    newest_own: Sample | None = field(default=None, init=False)  # the newest own state (its stamp: the agent's time)
    last_command: Command | None = field(default=None, init=False)  # the last command sent (for a repeated stamp)
    neighbour_ns: dict[int, int] = field(default_factory=dict, init=False)  # newest stamp seen per input UAV
    _waiting: tuple[Sample, int, int] | None = field(default=None, init=False)  # (own state, stamp, plan id)
    _waiting_since: float = field(default=0.0, init=False)
    _newest_own_ns: int | None = field(default=None, init=False)
    _commanded_ns: int | None = field(default=None, init=False)
    _last_state_wall: float = field(default=-math.inf, init=False)
    _next_status: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        self.input_ids = tuple(int(i) for i in self.input_ids)

    def configure(self, wait_for_neighbours: bool, sync_timeout: float, state_timeout: float,
                  status_period: float) -> None:
        """The settings, as changed at run time (``ros2 param set``); they apply from the next decision on."""
        self.wait_for_neighbours, self.sync_timeout = bool(wait_for_neighbours), float(sync_timeout)
        self.state_timeout, self.status_period = float(state_timeout), float(status_period)

    def neighbour_state(self, uav_id: int, stamp_ns: int) -> None:
        """A state of ``uav_id`` stamped ``stamp_ns`` arrived (ignored unless it is an input UAV)."""
        if uav_id in self.input_ids:
            self.neighbour_ns[uav_id] = max(self.neighbour_ns.get(uav_id, -1), int(stamp_ns))

    def own_state(self, sample: Sample, stamp_ns: int, plan_id: int, wall: float) -> OwnState:
        """An own state stamped ``stamp_ns`` naming plan ``plan_id`` arrived at wall time ``wall``."""
        self._last_state_wall = wall
        if self._commanded_ns is not None and stamp_ns <= self._commanded_ns:
            return OwnState.REPEAT if stamp_ns == self._commanded_ns else OwnState.OLD
        if self._newest_own_ns is None or stamp_ns > self._newest_own_ns:
            self.newest_own, self._newest_own_ns = sample, int(stamp_ns)
        self._waiting, self._waiting_since = (sample, int(stamp_ns), int(plan_id)), wall
        return OwnState.WAITING

    def inputs_complete(self, stamp_ns: int, plan_id: int) -> bool:
        """Whether the inputs of the own state ``stamp_ns`` (naming ``plan_id``) are all there."""
        if plan_id >= 0 and not self.plan_known(plan_id):
            return False
        if not self.wait_for_neighbours:
            return True
        return all(self.neighbour_ns.get(n, -1) >= stamp_ns for n in self.input_ids)

    def due(self, wall: float) -> tuple[Sample, bool] | None:
        """The waiting own state to answer now and whether its inputs are complete, or None (none waits,
        or its inputs are incomplete and ``sync_timeout`` has not passed). Ask after every input."""
        if self._waiting is None:
            return None
        sample, stamp_ns, plan_id = self._waiting
        complete = self.inputs_complete(stamp_ns, plan_id)
        if not complete:
            if wall - self._waiting_since <= self.sync_timeout:
                return None
            self.sync_timeouts += 1
        self._waiting = None
        return sample, complete

    def answering(self) -> None:
        """A due own state is being answered (it was usable): the agent no longer holds."""
        self.holding = False

    def status_due(self, stamp: float, answered: bool) -> bool:
        """Whether a formation status is due with the answer at simulated time ``stamp``; ``answered``: the
        answer is a command or the UAV has arrived (only then does the next period start)."""
        if stamp < self._next_status:
            return False
        if answered:
            self._next_status = stamp + self.status_period
        return True

    def commanded(self, stamp_ns: int, command: Command) -> None:
        """A command answering the own state ``stamp_ns`` was sent (``command``: to send it again)."""
        self._commanded_ns, self.last_command = int(stamp_ns), command

    def starts_holding(self, wall: float) -> bool:
        """True once when no own state has come for ``state_timeout`` wall s: the agent holds from now."""
        if not self.holding and wall - self._last_state_wall > self.state_timeout:
            self.holding = True
            return True
        return False
