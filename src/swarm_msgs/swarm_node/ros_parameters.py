"""Declare a :mod:`swarm_node.parameters` table on an rclpy node; validate every later set.

``declare(node, specs)`` declares each parameter with its descriptor (description, range,
choices as ``additional_constraints``, read-only), checks the start-up values (file, ``-p``) with
:func:`swarm_node.parameters.parameter_error` and raises :class:`ParameterError` naming every bad
one; it installs a set-parameters callback that runs the same check (plus the node's own
cross-parameter rule, if any) and refuses a bad set with its reason.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterValueException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter

from swarm_node.parameters import Parameter, ParameterError, parameter_error

INT64_MAX = 2**63 - 1


def descriptor(spec: Parameter) -> ParameterDescriptor:
    """The ROS descriptor of ``spec``: what ``ros2 param describe`` prints."""
    result = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                                 additional_constraints=spec.constraint())
    if spec.kind is float and (spec.minimum is not None or spec.maximum is not None):
        result.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if spec.minimum is None else float(spec.minimum),
            to_value=math.inf if spec.maximum is None else float(spec.maximum), step=0.0)]
    elif spec.kind is int and (spec.minimum is not None or spec.maximum is not None):
        result.integer_range = [IntegerRange(
            from_value=-INT64_MAX if spec.minimum is None else math.ceil(spec.minimum),
            to_value=INT64_MAX if spec.maximum is None else math.floor(spec.maximum), step=1)]
    return result


def _ros_default(spec: Parameter) -> Any:
    if spec.kind is list:  # an empty list has no type in ROS: declare it as a string array
        return RosParameter.Type.STRING_ARRAY if not spec.default else list(spec.default)
    return spec.default


def declare(node: Node, specs: Mapping[str, Parameter],
            cross_check: Callable[[dict[str, Any]], str | None] | None = None) -> dict[str, Any]:
    """Declare every parameter of ``specs`` on ``node``; return their start-up values by name.

    Raises :class:`ParameterError` (naming the node, each bad parameter and its constraint) when a
    start-up value is refused. Later sets run the same check and ``cross_check(values after the
    set)`` (a sentence, or None) and are refused with that reason.
    """
    errors = []
    for spec in specs.values():
        try:
            node.declare_parameter(spec.name, _ros_default(spec), descriptor(spec))
        except InvalidParameterValueException as error:  # outside the ROS range: the middleware's check
            errors.append(f"parameter {spec.name}: must be {spec.constraint()} ({error})")
    if errors:  # (a parameter refused at declaration is not declared: nothing more to read)
        raise ParameterError(f"{node.get_name()}: " + "; ".join(errors))
    values = {name: _value(node, spec) for name, spec in specs.items()}
    errors += [error for name, value in values.items() for error in [parameter_error(specs[name], value)] if error]
    if not errors and cross_check is not None:
        errors += [reason for reason in [cross_check(values)] if reason]
    if errors:
        raise ParameterError(f"{node.get_name()}: " + "; ".join(errors))

    def on_set(parameters: list[RosParameter]) -> SetParametersResult:
        changed = {p.name: p.value for p in parameters if p.name in specs}
        reasons = [error for name, value in changed.items() for error in [parameter_error(specs[name], value)] if error]
        if not reasons and cross_check is not None and changed:
            current = {name: _value(node, spec) for name, spec in specs.items()}
            reasons += [reason for reason in [cross_check({**current, **changed})] if reason]
        return SetParametersResult(successful=not reasons, reason="; ".join(reasons))

    node.add_on_set_parameters_callback(on_set)
    return values


def _value(node: Node, spec: Parameter) -> Any:
    try:
        value = node.get_parameter(spec.name).value
    except ParameterUninitializedException:  # an empty-list default: declared as a typed, unset array
        return []
    if spec.kind is list:
        return [] if value is None else list(value)
    return value
