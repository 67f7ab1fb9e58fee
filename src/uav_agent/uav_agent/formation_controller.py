"""The leader–follower formation controller on the references of uav_agent.leader_follower (§4.2).

Controller (:func:`formation_accel`), for each UAV m with slot reference (p_m, ṗ_m, p̈_m):

    u_m = p̈_m + kp (p_m − x_m) + kd (ṗ_m − v_m)
          + Σ_n a_mn [k1 (x_n − x_m + r_mn) + k2 (v_n − v_m + ṙ_mn)]   (states and r at t − τ)

with r_mn = p_m − p_n, ṙ_mn = ṗ_m − ṗ_n — i.e. Eq. (14) on the slot errors with the k3 term
replaced by PD slot tracking plus feedforward. The row of the ``leader`` UAV is zeroed: the
physical leader tracks the virtual leader only, the followers also listen to it.

Leader–follower reference (§4.2's structure, :func:`leader_corrected`, formation.yaml
``leader_follower.reference: leader``, the default): a follower's slot is its planned slot shifted
by the leader's deviation from the leader's plan, as received (delayed by τ):
p_m = ref_m(t) + x_L(t − τ) − ref_L(t − τ), ṗ_m = ṙef_m(t) + v_L(t − τ) − ṙef_L(t − τ), p̈_m = r̈ef_m(t),
i.e. the leader's received state plus the planned offset r_mL. A slowed leader therefore slows the
formation, and a straggler pulls its graph neighbours through the coupling. With ``reference:
slot`` every UAV tracks its own plan (independent trackers when k1 = k2 = 0). The deviations from
the plan ξ = x − ref obey ξ̈_m = −kp (ξ_m − ξ_L(t−τ)) − kd (ξ̇_m − ξ̇_L(t−τ)) − coupling, whose delay
margin is uav_agent.delay_margin.leader_follower_margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uav_agent.consensus import ConsensusGains, agent_consensus_accel, consensus_accel
from world_sim.timed_path import Reference


@dataclass(frozen=True)
class FormationGains:
    """Slot tracking kp [s⁻²], kd [s⁻¹]; consensus coupling k1 [s⁻²], k2 [s⁻¹]."""

    kp: float
    kd: float
    k1: float
    k2: float

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "k1", "k2"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name}: must be a finite number ≥ 0, got {value!r}")

    @property
    def consensus(self) -> ConsensusGains:
        """The coupling part as Eq. (14) gains (k3 = 0: replaced by slot tracking)."""
        return ConsensusGains(self.k1, self.k2, 0.0)


def formation_accel(
    positions: np.ndarray,
    velocities: np.ndarray,
    reference: Reference,
    adjacency: np.ndarray,
    gains: FormationGains,
    positions_delayed: np.ndarray | None = None,
    velocities_delayed: np.ndarray | None = None,
    reference_delayed: Reference | None = None,
    leader: int | None = 0,
) -> np.ndarray:
    """Leader–follower command (n, 3): slot feedforward + PD tracking + Eq. (14) coupling (module doc).

    positions/velocities: (n, 3) at t; reference: slots (n, 3) at t; adjacency (n, n); the delayed
    arguments are the states and slot references at t − τ (default: undelayed). The ``leader`` row
    of the adjacency is ignored (None: every UAV uses the coupling).
    """
    x, v = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
    xd = x if positions_delayed is None else np.asarray(positions_delayed, dtype=float)
    vd = v if velocities_delayed is None else np.asarray(velocities_delayed, dtype=float)
    rd = reference if reference_delayed is None else reference_delayed
    a = np.array(adjacency, dtype=float)
    if leader is not None:
        a[leader] = 0.0
    p, pv = np.asarray(rd.position), np.asarray(rd.velocity)
    rel_p, rel_v = p[:, None, :] - p[None, :, :], pv[:, None, :] - pv[None, :, :]
    coupling = consensus_accel(xd, vd, v, a, gains.consensus, 0.0, np.zeros(3), rel_p, rel_v)
    tracking = gains.kp * (reference.position - x) + gains.kd * (reference.velocity - v)
    return reference.acceleration + tracking + coupling


def agent_formation_accel(
    position: np.ndarray,
    velocity: np.ndarray,
    slot: Reference,
    own_position_delayed: np.ndarray,
    own_velocity_delayed: np.ndarray,
    neighbour_positions: np.ndarray,
    neighbour_velocities: np.ndarray,
    weights: np.ndarray,
    offsets: np.ndarray,
    offset_rates: np.ndarray,
    gains: FormationGains,
) -> np.ndarray:
    """:func:`formation_accel` for one UAV over the neighbours it has heard → (3,).

    slot: own reference (3,) at t; neighbour_*: (k, 3) at t − τ; weights (k,) a_mn; offsets and
    offset_rates (k, 3): r_mn = p_m − p_n and ṙ_mn at t − τ. Pass k = 0 neighbours for the leader.
    """
    x, v = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
    coupling = agent_consensus_accel(
        own_position_delayed,
        own_velocity_delayed,
        v,
        neighbour_positions,
        neighbour_velocities,
        weights,
        offsets,
        gains.consensus,
        0.0,
        np.zeros(3),
        offset_rates,
    )
    tracking = gains.kp * (np.asarray(slot.position) - x) + gains.kd * (np.asarray(slot.velocity) - v)
    return np.asarray(slot.acceleration) + tracking + coupling


def leader_corrected(slot: Reference, leader_plan: Reference, leader_position: np.ndarray,
                     leader_velocity: np.ndarray) -> Reference:
    """§4.2 follower reference: own planned slot + the leader's received deviation from its plan (module doc)."""
    return Reference(np.asarray(slot.position) + np.asarray(leader_position) - np.asarray(leader_plan.position),
                     np.asarray(slot.velocity) + np.asarray(leader_velocity) - np.asarray(leader_plan.velocity),
                     np.asarray(slot.acceleration))


def slot_errors(positions: np.ndarray, reference: Reference) -> np.ndarray:
    """|x_m − p_m| (m) per UAV: (..., n)."""
    return np.linalg.norm(np.asarray(positions) - np.asarray(reference.position), axis=-1)
