"""A node's ROS parameters as plain data, and the one validation of a value (no rclpy here).

Every node declares its parameters from one table of :class:`Parameter` (its package's
``*_parameters`` module): the default lives there and nowhere else; ``config/swarm_params.yaml``
holds only the values a run of the swarm sets differently. :func:`parameter_error` is the one
check of a value, used when the node starts (values from a file or ``-p``), on every later set
(``ros2 param set``) and by the launcher for ``--set`` before any process starts.

Ranges are closed as ROS ranges are (``FloatingPointRange``/``IntegerRange``: ``ros2 param describe``
shows them and the middleware rejects a value outside before the node sees it); an open end
("> 0") is marked with ``open_minimum``/``open_maximum`` and enforced here. Non-finite floats
are rejected unless ``allow_infinite``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

Value = bool | int | float | str | list[str]


class ParameterError(ValueError):
    """A parameter value that a node refuses: names the node, the parameter and the constraint."""


@dataclass(frozen=True)
class Parameter:
    """One ROS parameter of a node: its name, default (which also fixes its type), meaning and range."""

    name: str
    default: Value
    description: str
    minimum: float | None = None
    maximum: float | None = None
    open_minimum: bool = False  # value > minimum (ROS ranges are closed: the bound itself is refused here)
    open_maximum: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False  # a change cannot take effect after start-up

    def __post_init__(self) -> None:
        error = parameter_error(self, self.default)
        if error is not None:
            raise ValueError(f"default of {error}")

    @property
    def kind(self) -> type:
        """The Python type of the value (bool, int, float, str or list of str)."""
        return type(self.default)

    def constraint(self) -> str:
        """The accepted values in words, e.g. ``a float > 0`` or ``one of lockstep, free``."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        words = {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list of strings"}
        parts = [words[self.kind]]
        if self.minimum is not None:
            parts.append(f"{'>' if self.open_minimum else '>='} {self.minimum:g}")
        if self.maximum is not None:
            parts.append(f"{'<' if self.open_maximum else '<='} {self.maximum:g}")
        return " ".join(parts[:1]) + (" " + " and ".join(parts[1:]) if parts[1:] else "")


def _type_matches(spec: Parameter, value: object) -> bool:
    if spec.kind is bool or isinstance(value, bool):
        return isinstance(value, bool) and spec.kind is bool
    if spec.kind is float:
        return isinstance(value, int | float)
    if spec.kind is list:
        return isinstance(value, list | tuple) and all(isinstance(item, str) for item in value)
    return isinstance(value, spec.kind)


def parameter_error(spec: Parameter, value: object) -> str | None:
    """Why ``value`` is not acceptable for ``spec`` (a sentence naming it and the constraint), or None."""
    if not _type_matches(spec, value):
        return f"parameter {spec.name}: expected {spec.constraint()}, got {value!r}"
    if spec.choices and value not in spec.choices:
        return f"parameter {spec.name}: must be {spec.constraint()}, got {value!r}"
    if spec.kind in (int, float):
        number = float(value)  # type: ignore[arg-type]
        too_low = spec.minimum is not None and (number <= spec.minimum if spec.open_minimum else number < spec.minimum)
        too_high = spec.maximum is not None and (number >= spec.maximum if spec.open_maximum else number > spec.maximum)
        if not math.isfinite(number) or too_low or too_high:
            return f"parameter {spec.name}: must be {spec.constraint()} (finite), got {value!r}"
    return None


def table(parameters: Iterable[Parameter]) -> dict[str, Parameter]:
    """A node's parameters by name; a name declared twice is a programming error."""
    result: dict[str, Parameter] = {}
    for spec in parameters:
        if spec.name in result:
            raise ValueError(f"parameter {spec.name} declared twice")
        result[spec.name] = spec
    return result


def validate(specs: Mapping[str, Parameter], values: Mapping[str, object], node: str = "") -> None:
    """Raise :class:`ParameterError` naming every unknown name and refused value of ``values``."""
    where = f"{node}: " if node else ""
    errors = [f"{where}unknown parameter {name} (declared: {', '.join(sorted(specs))})"
              for name in values if name not in specs]
    errors += [f"{where}{error}" for name, value in values.items() if name in specs
               for error in [parameter_error(specs[name], value)] if error]
    if errors:
        raise ParameterError("; ".join(errors))


def defaults(specs: Mapping[str, Parameter]) -> dict[str, Value]:
    """Every parameter's default value, by name."""
    return {name: spec.default for name, spec in specs.items()}
