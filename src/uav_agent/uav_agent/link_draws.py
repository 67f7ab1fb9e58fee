"""The seeded random draws of the link emulation: one uniform number per (seed, receiver, sender, stamp, draw).

The draws are a hash (a SplitMix64 chain) of a message's identity rather than a sequential stream,
so a message's fate does not depend on the order in which messages arrived. ``message_uniform``
draws for one message (the consensus inputs), ``message_uniforms`` for many senders at once (the
safety filter's traffic picture, uav_agent.traffic): the same numbers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

_MASK64 = (1 << 64) - 1
DRAW_LOSS, DRAW_JITTER = 0, 1  # the draw of a message's loss and of its jitter


def _splitmix64(value: int) -> int:
    value = (value + 0x9E3779B97F4A7C15) & _MASK64
    value = ((value ^ (value >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    value = ((value ^ (value >> 27)) * 0x94D049BB133111EB) & _MASK64
    return value ^ (value >> 31)


def message_uniform(seed: int, receiver: int, sender: int, stamp: float, draw: int) -> float:
    """A uniform number in [0, 1) determined by one message's identity (SplitMix64 hash chain)."""
    state = 0
    for part in (seed, receiver, sender, round(stamp * 1e9), draw):
        state = _splitmix64(state ^ (int(part) & _MASK64))
    return (state >> 11) * 2.0**-53


_GOLDEN, _MIX1, _MIX2 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)


def _splitmix64_array(value: NDArray[np.uint64]) -> NDArray[np.uint64]:
    value = value + _GOLDEN
    value = (value ^ (value >> np.uint64(30))) * _MIX1
    value = (value ^ (value >> np.uint64(27))) * _MIX2
    return value ^ (value >> np.uint64(31))


def message_uniforms(seed: int, receiver: int, senders: NDArray, stamp: float, draw: int) -> NDArray[np.float64]:
    """message_uniform for many senders at once: (K,) uniforms in [0, 1)."""
    with np.errstate(over="ignore"):
        state = _splitmix64_array(np.full(len(senders), np.uint64(int(seed) & _MASK64)))
        state = _splitmix64_array(state ^ np.uint64(int(receiver) & _MASK64))
        state = _splitmix64_array(state ^ np.asarray(senders, dtype=np.int64).astype(np.uint64))
        state = _splitmix64_array(state ^ np.uint64(round(stamp * 1e9) & _MASK64))
        state = _splitmix64_array(state ^ np.uint64(int(draw) & _MASK64))
    return (state >> np.uint64(11)).astype(np.float64) * 2.0**-53
