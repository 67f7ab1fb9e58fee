"""Parameters declared once: swarm_node's tables and validation, their ROS descriptors, one default each."""

from __future__ import annotations

import math

import pytest
import yaml
from conftest import REPO

from swarm_node.parameters import Parameter, ParameterError, parameter_error, table, validate

PARAMS = REPO / "config" / "swarm_params.yaml"


def tables() -> dict[str, dict[str, Parameter]]:
    """The parameter table of each node section of config/swarm_params.yaml."""
    from swarm_bringup.bringup_parameters import FOXGLOVE_PARAMETERS, MONITOR_PARAMETERS, RECORDER_PARAMETERS
    from swarm_planner.planner_parameters import PARAMETERS as PLANNER
    from uav_agent.agent_parameters import PARAMETERS as AGENT
    from world_sim.world_parameters import PARAMETERS as WORLD

    return {"world_sim": WORLD, "planner": PLANNER, "/**/agent": AGENT, "recorder": RECORDER_PARAMETERS,
            "foxglove_bridge": FOXGLOVE_PARAMETERS, "swarm_monitor": MONITOR_PARAMETERS}


def test_a_value_outside_its_range_type_or_choices_is_refused_with_the_constraint():
    period = Parameter("period", 0.5, "s", minimum=0.0, open_minimum=True)
    assert parameter_error(period, 0.1) is None and parameter_error(period, 2) is None  # an int is a float
    assert parameter_error(period, 0.0) == "parameter period: must be a number > 0 (finite), got 0.0"
    assert "finite" in parameter_error(period, math.nan) and "finite" in parameter_error(period, math.inf)
    assert "expected a number > 0" in parameter_error(period, "fast")
    assert "expected a number > 0" in parameter_error(period, True)  # a bool is no number here
    count = Parameter("count", 3, "n", minimum=1, maximum=10)
    assert parameter_error(count, 10) is None and "<= 10" in parameter_error(count, 11)
    assert "expected an integer" in parameter_error(count, 2.0)
    mode = Parameter("mode", "a", "m", choices=("a", "b"))
    assert parameter_error(mode, "b") is None and parameter_error(mode, "c") == \
        "parameter mode: must be one of a, b, got 'c'"
    names = Parameter("names", [""], "list")
    assert parameter_error(names, ["x", "y"]) is None and "list of strings" in parameter_error(names, ["x", 1])
    flag = Parameter("flag", False, "b")
    assert parameter_error(flag, True) is None and "a boolean" in parameter_error(flag, 1)
    upper = Parameter("upper", -1.0, "s", maximum=0.0, open_maximum=True)
    assert upper.constraint() == "a number < 0" and "< 0" in parameter_error(upper, 0.0)


def test_a_table_refuses_a_name_twice_and_a_default_outside_its_range():
    with pytest.raises(ValueError, match="declared twice"):
        table([Parameter("a", 1, ""), Parameter("a", 2, "")])
    with pytest.raises(ValueError, match="default of parameter a"):
        Parameter("a", 0, "", minimum=1)


def test_validate_names_the_node_each_unknown_name_and_each_bad_value():
    specs = table([Parameter("a", 1, "", minimum=0), Parameter("b", "x", "")])
    validate(specs, {"a": 3, "b": "y"}, node="n")
    with pytest.raises(ParameterError) as error:
        validate(specs, {"a": -1, "c": 2}, node="planner")
    assert "planner: unknown parameter c (declared: a, b)" in str(error.value)
    assert "planner: parameter a: must be an integer >= 0 (finite), got -1" in str(error.value)


def test_the_parameter_file_sets_only_declared_parameters_and_never_repeats_a_default():
    document = yaml.safe_load(PARAMS.read_text())
    known = tables()
    for section, body in document.items():
        assert section in known, f"{PARAMS}: unknown node section {section}"
        values = dict(body["ros__parameters"])
        values.pop("use_sim_time", None)  # rclpy's own parameter
        validate(known[section], values, node=f"{PARAMS} {section}")
        repeated = {name: value for name, value in values.items() if known[section][name].default == value}
        assert not repeated, f"{PARAMS} {section} repeats code defaults (one default per parameter): {repeated}"


def test_every_parameter_has_a_description_and_every_bounded_number_a_range():
    for node, specs in tables().items():
        for spec in specs.values():
            assert spec.description, (node, spec.name)
            if spec.kind in (int, float) and ("(> 0)" in spec.description or "(>= 0)" in spec.description):
                assert spec.minimum is not None, (node, spec.name, "the description states a bound the table lacks")


@pytest.mark.ros
def test_the_ros_descriptor_carries_the_range_and_a_bad_set_is_refused_with_its_reason():
    import rclpy
    from rclpy.parameter import Parameter as RosParameter

    from swarm_node.ros_parameters import declare

    specs = table([Parameter("period", 0.5, "Seconds (> 0)", minimum=0.0, open_minimum=True),
                   Parameter("count", 3, "Count", minimum=1, maximum=10),
                   Parameter("mode", "a", "Mode", choices=("a", "b"), read_only=True),
                   Parameter("names", [""], "Names"), Parameter("empty", [], "Nothing yet")])
    rclpy.init()
    try:
        node = rclpy.create_node("parameter_test", parameter_overrides=[RosParameter("count", value=4)])
        values = declare(node, specs, cross_check=lambda v: "count 5 is unlucky" if v["count"] == 5 else None)
        assert values == {"period": 0.5, "count": 4, "mode": "a", "names": [""], "empty": []}
        described = {d.name: d for d in node.describe_parameters(["period", "count", "mode"])}
        assert described["period"].floating_point_range[0].from_value == 0.0
        assert described["count"].integer_range[0].to_value == 10 and described["mode"].read_only
        assert described["mode"].additional_constraints == "one of a, b"
        refused = {
            "period": node.set_parameters([RosParameter("period", value=0.0)])[0],  # the open bound: ours
            "nan": node.set_parameters([RosParameter("period", value=math.nan)])[0],
            "range": node.set_parameters([RosParameter("count", value=11)])[0],  # rclpy's range check
            "cross": node.set_parameters([RosParameter("count", value=5)])[0],
            "read-only": node.set_parameters([RosParameter("mode", value="b")])[0],
        }
        assert not any(result.successful for result in refused.values())
        assert "> 0" in refused["period"].reason and "unlucky" in refused["cross"].reason
        assert node.set_parameters([RosParameter("count", value=7)])[0].successful
        assert node.get_parameter("count").value == 7
        node.destroy_node()
        bad = rclpy.create_node("parameter_test_bad", parameter_overrides=[RosParameter("period", value=-1.0)])
        with pytest.raises(ParameterError, match="parameter_test_bad: parameter period: must be a number > 0"):
            declare(bad, specs)
        bad.destroy_node()
    finally:
        rclpy.try_shutdown()
