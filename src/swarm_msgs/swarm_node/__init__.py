"""The conventions every node process of the swarm follows, apart from the topic names (swarm_topics).

* :mod:`swarm_node.parameters` — a node's ROS parameters as plain data (name, default, description,
  range, choices, read-only) and the one function that validates a value; imports no rclpy, so pure
  cores ship their own parameter tables and the launcher checks ``--set`` values before anything starts.
* :mod:`swarm_node.ros_parameters` — declares such a table on an rclpy node with
  ``ParameterDescriptor``/``FloatingPointRange``/``IntegerRange`` and validates every later set.
* :mod:`swarm_node.lifecycle` — the process lifecycle: quiet signal handling, sliced spin, bounded
  teardown, publish counts.
"""
