"""The ROS parameters of the bring-up nodes (recorder, Foxglove bridge, run monitor), as plain tables."""

from __future__ import annotations

from swarm_node.parameters import Parameter, table

# every swarm topic but the per-instant batches that duplicate the per-UAV ones (/swarm/states, formation_status)
TOPIC_PATTERN = r"^(/clock|/diagnostics|/swarm/(?!(states|formation_status)$).*|/world/.*|/uav\d+/.*)$"

RECORDER_PARAMETERS = table((
    Parameter("output", "", "Bag folder to create (must not exist)", read_only=True),
    Parameter("topic_pattern", TOPIC_PATTERN, "Regular expression of the topic names to record", read_only=True),
    Parameter("discovery_period", 0.5, "Wall seconds between topic discoveries (> 0)", minimum=0.0,
              open_minimum=True, read_only=True),
))

FOXGLOVE_PARAMETERS = table((
    Parameter("port", 8765, "TCP port of the Foxglove WebSocket server (0: any free port)", minimum=0, maximum=65535,
              read_only=True),
    Parameter("address", "127.0.0.1", "Address to listen on (127.0.0.1: this machine only; 0.0.0.0: every interface)",
              read_only=True),
    Parameter("topic_pattern", TOPIC_PATTERN, "Regular expression of the topic names to forward", read_only=True),
    Parameter("discovery_period", 0.5, "Wall seconds between topic discoveries (> 0)", minimum=0.0,
              open_minimum=True, read_only=True),
))

MONITOR_PARAMETERS = table((
    Parameter("scenario", "", "Path of the scenario YAML the run flies", read_only=True),
    Parameter("formation_config", "", "Formation file of the agents (its graph gives the relative formation "
                                      "metrics; empty: none)", read_only=True),
    Parameter("timeout", 600.0, "Simulated seconds after which the run is over (the world's end_time; > 0)",
              minimum=0.0, open_minimum=True, read_only=True),
    Parameter("real_time_factor", 0.0, "The run's real-time factor (0: uncapped lockstep): bounds its wall time",
              minimum=0.0, read_only=True),
    Parameter("startup_timeout", 120.0, "Wall seconds until the simulated clock must run (> 0)", minimum=0.0,
              open_minimum=True, read_only=True),
    Parameter("batched_status", False, "The agents send formation statuses batched on /swarm/formation_status",
              read_only=True),
    Parameter("summary", "summary.json", "Where to write the run's summary.json", read_only=True),
    Parameter("context", "{}", "The run's settings recorded in summary.json (JSON object)", read_only=True),
    Parameter("status_period", 30.0, "Simulated seconds between plain status lines on stdout (0: none)",
              minimum=0.0, read_only=True),
    Parameter("status_live", False, "One live status line on the terminal instead of plain lines (swarm run sets "
                                    "it when its output is a terminal)", read_only=True),
))
