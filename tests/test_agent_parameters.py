"""The agent node's parameter table (uav_agent.agent_parameters) and its use at start-up."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import REPO

from swarm_node.parameters import ParameterError, parameter_error, validate
from uav_agent.agent_core import LinkSettings
from uav_agent.agent_parameters import (
    LINK_FIELDS,
    PARAMETERS,
    SAFETY_FIELDS,
    VEHICLE_PARAMETERS,
    delay_error,
    link_values,
    parse_group,
    safety_values,
)
from uav_agent.safety_filter import SafetySettings
from world_sim.world_parameters import PARAMETERS as WORLD_PARAMETERS


def test_the_link_defaults_are_the_models_and_every_range_is_declared() -> None:
    defaults = LinkSettings()
    for name, field in LINK_FIELDS.items():
        expected = -1.0 if name == "communication_delay" else getattr(defaults, field)
        assert PARAMETERS[name].default == expected and PARAMETERS[name].minimum is not None, name
    assert PARAMETERS["state_input"].choices == ("swarm", "swarm_states", "odometry")
    assert PARAMETERS["command_output"].choices == ("uav", "swarm_commands")
    assert {name for name, spec in PARAMETERS.items() if spec.read_only} == {
        "uav_id", "formation_config", "seed", "state_input", "command_output", "world_frame", "velocity_setpoint",
        "max_extrapolation", "safety_filter", "scenario", "climb_rate_max", "climb_rate_min", "control_period"}
    for name in ("state_timeout", "status_period", "sync_timeout", "setpoint_horizon"):
        assert parameter_error(PARAMETERS[name], 0.0) and not parameter_error(PARAMETERS[name], 0.1), name


def test_the_safety_defaults_are_the_filters_and_the_vehicle_parameters_are_the_worlds() -> None:
    defaults = SafetySettings()
    for name, field in SAFETY_FIELDS.items():
        assert PARAMETERS[name].default == getattr(defaults, field) and PARAMETERS[name].minimum == 0.0, name
    assert safety_values({name: PARAMETERS[name].default for name in SAFETY_FIELDS}) == {
        field: getattr(defaults, field) for field in SAFETY_FIELDS.values()}
    for name in VEHICLE_PARAMETERS:
        assert PARAMETERS[name] is WORLD_PARAMETERS[name], name  # one declaration: the world's
    assert parameter_error(PARAMETERS["safety_traffic_horizon"], 0.0)


def test_communication_delay_is_the_formation_configs_at_minus_one_or_a_delay() -> None:
    assert delay_error({"communication_delay": -1.0}) is None and delay_error({"communication_delay": 0.0}) is None
    assert delay_error({}) is None
    assert "communication_delay" in delay_error({"communication_delay": -0.5})
    assert parameter_error(PARAMETERS["communication_delay"], -2.0)
    values = {name: spec.default for name, spec in PARAMETERS.items()}
    assert LinkSettings(**link_values(values, formation_tau=0.3)) == LinkSettings(tau=0.3)
    assert link_values({**values, "communication_delay": 0.0}, formation_tau=0.3)["tau"] == 0.0


def test_the_launcher_check_names_the_parameter_and_the_constraint() -> None:
    with pytest.raises(ParameterError, match=r"state_input.*one of swarm, swarm_states, odometry"):
        validate(PARAMETERS, {"state_input": "carrier_pigeon"}, node="agent3")


def test_the_group_option() -> None:
    assert parse_group([]) is None
    assert parse_group(["--group", "4,1,2"]) == [4, 1, 2]
    for bad in ("1,x", "1,1", "-1", ""):
        with pytest.raises(SystemExit) as stop:
            parse_group(["--group", bad])
        assert stop.value.code == 2


@pytest.mark.ros
@pytest.mark.parametrize(("name", "value", "words"), [
    ("state_input", "carrier_pigeon", "one of swarm, swarm_states, odometry"),
    ("sync_timeout", "0.0", "> 0"),
    ("communication_delay", "-0.5", "communication_delay: must be >= 0"),
    ("uav_id", "12", "not a node of the formation graph"),
    ("safety_filter", "true", "safety_filter: needs the parameter scenario"),
    ("scenario", "/no/such/scenario.yaml", "/no/such/scenario.yaml"),
])
def test_a_bad_start_up_value_ends_the_agent_with_a_message(name: str, value: str, words: str) -> None:
    result = subprocess.run([sys.executable, "-m", "uav_agent.agent_node", "--ros-args", "-p",
                             f"formation_config:={REPO / 'config' / 'formation.yaml'}", "-p", f"{name}:={value}"],
                            cwd=REPO, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("agent_node: ") and words in result.stderr and "Traceback" not in result.stderr
