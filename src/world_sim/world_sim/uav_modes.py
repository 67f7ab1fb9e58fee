"""The flight modes of a UAV: the values of ``swarm_msgs/UavState.MODE_*`` for the pure cores.

The message is the interface's definition; pure code cannot import message types, so these
mirror it and ``tests/test_msgs_roundtrip.py`` checks that they are equal. Nodes use the
message's constants.
"""

from enum import IntEnum


class UavMode(IntEnum):
    """``swarm_msgs/UavState.mode``."""

    IDLE = 0  # on the ground / not yet commanded
    FLYING = 1  # following commands
    HOLDING = 2  # agent holds (no plan or stale inputs)
    ARRIVED = 3  # within goal tolerance
    COLLIDED = 4  # hit terrain, an obstacle or another UAV


MODE_IDLE, MODE_FLYING, MODE_HOLDING, MODE_ARRIVED, MODE_COLLIDED = (int(mode) for mode in UavMode)
