"""What one agent knows of every other UAV for its safety filter: /swarm/states through the link emulation.

Pure (no ROS). Every swarm snapshot (the world's /swarm/states of one stamp) passes the same
per-pair link emulation as the consensus inputs (agent_core.LinkSettings and
link_draws.message_uniform, vectorized over the senders: the same hash, so a message the
consensus loses is lost here too): a row is lost with ``loss_probability``, else released
``extra_delay`` + jitter after its stamp. :meth:`TrafficPicture.known` returns, at the agent's time
``now``, each other UAV's newest released state and its age, never the world's undelayed truth.
A UAV not heard for ``timeout`` s drops out (its prediction would be meaningless). A UAV whose last
state says FLYING flies under its agent, and so under this same filter: it cooperates (the pair
barrier of safety_filter); one that holds, has arrived or collided stays in with its last state as
non-cooperating (predicted at constant velocity).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from uav_agent.link_draws import DRAW_JITTER, DRAW_LOSS, message_uniforms
from uav_agent.safety_geometry import Traffic
from world_sim.uav_modes import MODE_FLYING

if TYPE_CHECKING:
    from uav_agent.agent_core import LinkSettings

@dataclass(frozen=True)
class _Snapshot:
    """The rows of one swarm snapshot still on their way (released at ``release``)."""

    stamp: float
    release: NDArray[np.float64]
    ids: NDArray[np.int64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    modes: NDArray[np.int64]

    def rows(self, keep: NDArray[np.bool_]) -> _Snapshot:
        return _Snapshot(self.stamp, self.release[keep], self.ids[keep], self.positions[keep], self.velocities[keep],
                         self.modes[keep])


class TrafficPicture:
    """The other UAVs' last released states as one agent knows them (module docstring)."""

    def __init__(self, uav_id: int, link: LinkSettings, seed: int, timeout: float) -> None:
        self.uav_id, self.link, self.seed, self.timeout = int(uav_id), link, int(seed), float(timeout)
        self.pending: list[_Snapshot] = []
        self.ids = np.zeros(0, dtype=np.int64)
        self.stamps = np.zeros(0)
        self.positions = np.zeros((0, 3))
        self.velocities = np.zeros((0, 3))
        self.modes = np.zeros(0, dtype=np.int64)
        self.lost = 0

    def receive(self, stamp: float, ids: NDArray, positions: NDArray, velocities: NDArray, modes: NDArray) -> None:
        """One swarm snapshot (every UAV's state and mode of ``stamp``); this UAV's own row is ignored."""
        ids = np.asarray(ids, dtype=np.int64)
        keep = (ids != self.uav_id) & np.isfinite(positions).all(axis=1) & np.isfinite(velocities).all(axis=1)
        link = self.link
        if link.loss_probability > 0:
            lost = message_uniforms(self.seed, self.uav_id, ids, stamp, DRAW_LOSS) < link.loss_probability
            self.lost += int((lost & keep).sum())
            keep &= ~lost
        release = np.full(len(ids), stamp + link.extra_delay)
        if link.delay_jitter > 0:
            release += link.delay_jitter * message_uniforms(self.seed, self.uav_id, ids, stamp, DRAW_JITTER)
        self.pending.append(_Snapshot(float(stamp), release, ids, np.asarray(positions, float),
                                      np.asarray(velocities, float), np.asarray(modes, dtype=np.int64)).rows(keep))

    def _release(self, now: float) -> None:
        still = []
        for snapshot in sorted(self.pending, key=lambda item: item.stamp):
            ready = snapshot.release <= now
            if ready.any():
                self._update(snapshot.rows(ready))
            if not ready.all():
                still.append(snapshot.rows(~ready))
        self.pending = still

    def _update(self, snapshot: _Snapshot) -> None:
        ids = snapshot.ids
        new = np.setdiff1d(ids, self.ids)
        if len(new):
            self.ids = np.concatenate([self.ids, new])
            order = np.argsort(self.ids, kind="stable")
            self.ids = self.ids[order]
            self.stamps = np.concatenate([self.stamps, np.full(len(new), -np.inf)])[order]
            self.positions = np.concatenate([self.positions, np.zeros((len(new), 3))])[order]
            self.velocities = np.concatenate([self.velocities, np.zeros((len(new), 3))])[order]
            self.modes = np.concatenate([self.modes, np.zeros(len(new), dtype=np.int64)])[order]
        rows = np.searchsorted(self.ids, ids)
        newer = snapshot.stamp > self.stamps[rows]
        rows = rows[newer]
        self.stamps[rows] = snapshot.stamp
        self.positions[rows] = snapshot.positions[newer]
        self.velocities[rows] = snapshot.velocities[newer]
        self.modes[rows] = snapshot.modes[newer]

    def known(self, now: float) -> Traffic:
        """Every other UAV's newest state released by ``now`` and not older than ``timeout``."""
        self._release(now)
        ages = now - self.stamps
        fresh = (ages >= 0) & (ages <= self.timeout)
        return Traffic(self.positions[fresh], self.velocities[fresh], ages[fresh],
                       tuple(self.ids[fresh].tolist()), self.modes[fresh] == MODE_FLYING)
