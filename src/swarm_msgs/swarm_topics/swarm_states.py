"""swarm_msgs/SwarmState to and from numpy arrays (the packed states of one control instant)."""

from __future__ import annotations

import array
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from swarm_msgs.msg import SwarmState


@dataclass(frozen=True)
class SwarmStates:
    """The states of one control instant as arrays; row k is UAV ``uav_ids[k]``."""

    stamp_ns: int
    plan_id: int
    uav_ids: NDArray[np.int64]  # (N,)
    positions: NDArray[np.float64]  # (N, 3) m
    velocities: NDArray[np.float64]  # (N, 3) m/s
    modes: NDArray[np.uint8]  # (N,)


def _doubles(values: NDArray) -> array.array:
    packed = array.array("d")
    packed.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return packed


def pack_swarm_state(msg: SwarmState, plan_id: int, uav_ids: NDArray, positions: NDArray, velocities: NDArray,
                     headings: NDArray, flight_path_angles: NDArray, airspeeds: NDArray, modes: NDArray) -> SwarmState:
    """Fill ``msg`` (its header already set) with N UAVs' states; returns it."""
    msg.plan_id = int(plan_id)
    msg.uav_ids = array.array("I", np.asarray(uav_ids, dtype=np.uint32).tobytes())
    msg.positions, msg.velocities = _doubles(positions), _doubles(velocities)
    msg.headings, msg.flight_path_angles, msg.airspeeds = (_doubles(headings), _doubles(flight_path_angles),
                                                           _doubles(airspeeds))
    msg.modes = np.asarray(modes, dtype=np.uint8).tobytes()
    return msg


def unpack_swarm_state(msg: SwarmState) -> SwarmStates:
    """The arrays of ``msg``; ValueError (naming the field) if their lengths do not match uav_ids."""
    n = len(msg.uav_ids)
    for name, per_uav in (("positions", 3), ("velocities", 3), ("modes", 1)):
        if len(getattr(msg, name)) != per_uav * n:
            raise ValueError(f"SwarmState.{name}: {len(getattr(msg, name))} values for {n} UAVs")
    stamp = msg.header.stamp
    return SwarmStates(stamp.sec * 1_000_000_000 + stamp.nanosec, int(msg.plan_id),
                       np.frombuffer(msg.uav_ids, dtype=np.uint32).astype(np.int64),
                       np.frombuffer(msg.positions, dtype=np.float64).reshape(n, 3),
                       np.frombuffer(msg.velocities, dtype=np.float64).reshape(n, 3),
                       np.frombuffer(bytes(msg.modes), dtype=np.uint8))
