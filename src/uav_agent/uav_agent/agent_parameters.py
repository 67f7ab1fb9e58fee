"""The agent node's ROS parameters as one plain table (defaults, meanings, ranges; config/swarm_params.yaml
sets the values a run of the swarm uses), the rule on ``communication_delay``, and the process's
one command-line option, ``--group``.

``LINK_FIELDS`` maps the link parameters to the fields of :class:`uav_agent.agent_core.LinkSettings`
(their defaults are its defaults).
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence

from swarm_node.parameters import Parameter, table
from uav_agent.agent_core import LinkSettings
from uav_agent.safety_filter import SafetySettings
from world_sim.world_parameters import PARAMETERS as WORLD_PARAMETERS

STATE_INPUTS = ("swarm", "swarm_states", "odometry")
COMMAND_OUTPUTS = ("uav", "swarm_commands")
FORMATION_DELAY = -1.0  # communication_delay: the formation config's consensus.tau

_LINK = LinkSettings()
_SAFETY = SafetySettings()

SAFETY_FIELDS = {  # parameter -> SafetySettings field
    "safety_decay_rate": "decay_rate", "safety_traffic_horizon": "traffic_horizon",
    "safety_model_margin": "model_margin", "safety_age_growth": "age_growth",
    "safety_obstacle_speed_change": "obstacle_speed_change", "safety_traffic_timeout": "traffic_timeout",
    "safety_tolerance": "tolerance", "safety_barrier_cap": "barrier_cap", "safety_takeoff_ramp": "takeoff_ramp",
}
VEHICLE_PARAMETERS = ("climb_rate_max", "climb_rate_min", "control_period")  # the world's, passed by the run

LINK_FIELDS = {  # parameter -> LinkSettings field
    "communication_delay": "tau", "extra_delay": "extra_delay", "delay_jitter": "delay_jitter",
    "loss_probability": "loss_probability", "max_message_age": "max_message_age",
    "future_tolerance": "future_tolerance", "neighbour_timeout": "neighbour_timeout",
    "max_extrapolation": "max_extrapolation", "blend_time": "blend_time",
}

PARAMETERS = table((
    Parameter("uav_id", 0, "UAV id (>= 0)", minimum=0, read_only=True),
    Parameter("formation_config", "", "Formation/consensus YAML (config/formation.yaml)", read_only=True),
    Parameter("seed", 0, "Seed of the loss/jitter injection", read_only=True),
    Parameter("state_timeout", 2.0, "Hold when no own state came for this many wall seconds (> 0)", minimum=0.0,
              open_minimum=True),
    Parameter("status_period", 0.5, "Simulated seconds between formation status messages (> 0)", minimum=0.0,
              open_minimum=True),
    Parameter("wait_for_neighbours", True, "Command for a stamp only once every graph neighbour's state of that "
              "stamp arrived (reproducible lockstep runs); false: as soon as the own state is there"),
    Parameter("sync_timeout", 1.0, "Wall seconds to wait for the neighbours' states and the plan in force (> 0)",
              minimum=0.0, open_minimum=True),
    Parameter("state_input", "swarm", "Where states come from: swarm (swarm_msgs/UavState on /uavN/state) | "
              "swarm_states (swarm_msgs/SwarmState on /swarm/states) | odometry (nav_msgs/Odometry on /uavN/odom)",
              choices=STATE_INPUTS, read_only=True),
    Parameter("command_output", "uav", "Where commands go: uav (geometry_msgs/AccelStamped on /uavN/cmd_accel) | "
              "swarm_commands (one swarm_msgs/SwarmCommand per process and stamp on /swarm/commands)",
              choices=COMMAND_OUTPUTS, read_only=True),
    Parameter("world_frame", "world", "Odometry input: the header frame_id states must be given in ('' accepts any)",
              read_only=True),
    Parameter("velocity_setpoint", False, "Also publish geometry_msgs/TwistStamped velocity setpoints on /uavN/cmd_vel",
              read_only=True),
    Parameter("setpoint_horizon", 0.1, "Velocity setpoint = v + a * horizon, s (> 0)", minimum=0.0, open_minimum=True),
    Parameter("communication_delay", FORMATION_DELAY, "Delay tau used by the consensus protocol, s (>= 0; -1: the "
              "formation config's consensus.tau)", minimum=FORMATION_DELAY),
    Parameter("extra_delay", _LINK.extra_delay, "Injected extra delay on neighbour links, s (>= 0)", minimum=0.0),
    Parameter("delay_jitter", _LINK.delay_jitter, "Injected uniform jitter on neighbour links, s (>= 0)",
              minimum=0.0),
    Parameter("loss_probability", _LINK.loss_probability, "Injected neighbour-message loss probability in [0, 1]",
              minimum=0.0, maximum=1.0),
    Parameter("max_message_age", _LINK.max_message_age, "Drop messages older than this, s (>= 0)", minimum=0.0),
    Parameter("future_tolerance", _LINK.future_tolerance, "Drop messages stamped further ahead than this, s (>= 0)",
              minimum=0.0),
    Parameter("neighbour_timeout", _LINK.neighbour_timeout, "Neighbour not heard for this long leaves the sum, s "
              "(>= 0)", minimum=0.0),
    Parameter("max_extrapolation", _LINK.max_extrapolation, "Dead-reckon a neighbour's last sample at most this "
              "long, s (>= 0; fixed at start-up: the neighbour histories are built with it)", minimum=0.0,
              read_only=True),
    Parameter("blend_time", _LINK.blend_time, "Corner blending time of the reference path, s (>= 0; from the next "
              "plan on)", minimum=0.0),
    Parameter("safety_filter", True, "Filter every command through the safety filter (uav_agent.safety_filter): "
              "separation, terrain, obstacles and geofence kept whatever the plan; needs scenario", read_only=True),
    Parameter("scenario", "", "Scenario YAML: the safety filter's terrain, obstacles, flying range and limits "
              "(the world's file)", read_only=True),
    *(WORLD_PARAMETERS[name] for name in VEHICLE_PARAMETERS),  # the vehicle the filter protects: the world's values
    Parameter("safety_decay_rate", _SAFETY.decay_rate, "Safety filter: how fast the barrier h may fall, 1/s "
              "(h(x+) >= (1 - rate * period) h(x); >= 0)", minimum=0.0),
    Parameter("safety_traffic_horizon", _SAFETY.traffic_horizon, "Safety filter: look-ahead against other UAVs and "
              "moving obstacles, s (> 0)", minimum=0.0, open_minimum=True, maximum=120.0),
    Parameter("safety_model_margin", _SAFETY.model_margin, "Safety filter: allowance added to every limit for the "
              "prediction model's error, m (>= 0)", minimum=0.0),
    Parameter("safety_age_growth", _SAFETY.age_growth, "Safety filter: traffic margin per second of state age and "
              "look-ahead, m/s (>= 0)", minimum=0.0),
    Parameter("safety_obstacle_speed_change", _SAFETY.obstacle_speed_change, "Safety filter: assumed bound on a "
              "moving obstacle's velocity change, m/s (>= 0; the guarantee holds within it)", minimum=0.0),
    Parameter("safety_traffic_timeout", _SAFETY.traffic_timeout, "Safety filter: a UAV not heard for this long is "
              "no longer predicted, s (> 0)", minimum=0.0, open_minimum=True),
    Parameter("safety_barrier_cap", _SAFETY.barrier_cap, "Safety filter: the barrier condition acts on min(h, "
              "cap): commands are left alone while every margin exceeds it, m (> 0)", minimum=0.0, open_minimum=True),
    Parameter("safety_tolerance", _SAFETY.tolerance, "Safety filter: how far h may dip below 0 (sampling jitter) "
              "before a command counts as a fallback, m (>= 0)", minimum=0.0),
    Parameter("safety_takeoff_ramp", _SAFETY.takeoff_ramp, "Safety filter: the outer fraction of the take-off and "
              "landing zones over which the terrain rule ramps in to its full value at the zone's edge (0: a step "
              "at the edge; in [0, 1])", minimum=0.0, maximum=1.0),
))


def delay_error(values: Mapping[str, object]) -> str | None:
    """The rule beyond the range (``declare``'s cross-check): ``communication_delay`` is -1 or >= 0."""
    delay = values.get("communication_delay", FORMATION_DELAY)
    if isinstance(delay, int | float) and FORMATION_DELAY < delay < 0:
        return f"parameter communication_delay: must be >= 0 (or {FORMATION_DELAY:g}: the formation config's), " \
               f"got {delay!r}"
    return None


def link_values(values: Mapping[str, object], formation_tau: float) -> dict[str, float]:
    """The LinkSettings fields from the link parameters in ``values`` (communication_delay -1: ``formation_tau``)."""
    fields = {field: float(values[name]) for name, field in LINK_FIELDS.items()}  # type: ignore[arg-type]
    if fields["tau"] < 0:
        fields["tau"] = formation_tau
    return fields


def safety_values(values: Mapping[str, object]) -> dict[str, float]:
    """The SafetySettings fields from the ``safety_*`` parameters in ``values``."""
    return {field: float(values[name]) for name, field in SAFETY_FIELDS.items()}  # type: ignore[arg-type]


def parse_group(args: Sequence[str]) -> list[int] | None:
    """The UAV ids of ``--group 0,1,2`` among the non-ROS arguments (None: one agent); a malformed value
    exits 2 with a usage message (argparse)."""
    parser = argparse.ArgumentParser(prog="agent_node")
    parser.add_argument("--group", default=None, help="comma-separated UAV ids to run in this process")
    options = parser.parse_args(list(args))
    if options.group is None:
        return None
    try:
        group = [int(i) for i in options.group.split(",")]
    except ValueError:
        parser.error(f"--group: expected comma-separated integers, got {options.group!r}")
    if not group or min(group) < 0 or len(set(group)) != len(group):
        parser.error("--group: ids must be distinct integers >= 0")
    return group
