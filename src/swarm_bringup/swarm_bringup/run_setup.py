"""From options to a startable run: check the inputs, choose or derive the formation, describe the processes.

:func:`plan_run` is what ``swarm run`` and ``swarm.launch.py`` both call before anything starts:
it checks the formation against the scenario, validates every parameter the description sets
(``--set`` included) against the nodes' parameter tables, creates the output folder, writes the
derived formation (or copies the one that flies) there, and returns the
:class:`~swarm_bringup.run_description.RunDescription`. Errors raise with a message naming the
file or option and the constraint (callers exit 2).
"""

from __future__ import annotations

import argparse
import os
import shutil
from pathlib import Path

import yaml

from swarm_bringup import run_description
from swarm_bringup.run_description import RunDescription, RunError, describe_run
from swarm_node.parameters import Parameter, validate
from uav_agent.delay_margin import delay_margin, leader_follower_margin
from uav_agent.derived_formation import derived_formation
from uav_agent.formation_config import ConfigError, load_config
from world_sim.scenario import Scenario


def parameter_tables() -> dict[str, dict[str, Parameter]]:
    """The parameter table of each node executable of a run (package, executable) -> specs."""
    from swarm_bringup.bringup_parameters import FOXGLOVE_PARAMETERS, MONITOR_PARAMETERS, RECORDER_PARAMETERS
    from swarm_planner.planner_parameters import PARAMETERS as PLANNER
    from uav_agent.agent_parameters import PARAMETERS as AGENT
    from world_sim.world_parameters import PARAMETERS as WORLD

    return {"world_node": WORLD, "planner_node": PLANNER, "agent_node": AGENT, "recorder_node": RECORDER_PARAMETERS,
            "foxglove_bridge": FOXGLOVE_PARAMETERS, "run_monitor": MONITOR_PARAMETERS}


def formation_mismatch(scenario: Scenario, scenario_path: Path, formation_path: Path) -> str | None:
    """Why a formation file cannot fly a scenario (its graph must have one node per UAV id), or None."""
    try:
        config = load_config(formation_path)
    except ConfigError as error:
        return str(error)
    nodes = set(range(config.graph.n))
    ids = {int(i) for i in scenario.uav_ids}
    if config.graph.n != scenario.n_uavs or ids != nodes:
        return (f"--formation {formation_path} has a graph of {config.graph.n} UAVs (ids 0..{config.graph.n - 1}) "
                f"but {scenario_path} has {scenario.n_uavs} UAVs (ids {sorted(ids)}); "
                f"not in the graph: {sorted(ids - nodes)}, without a UAV: {sorted(nodes - ids)}")
    return None


def write_derived_formation(scenario: Scenario, path: Path) -> None:
    """Write the formation derived from the scenario (uav_agent.derived_formation) with the gains of
    config/formation.yaml; print its delay margins. Raises RunError when it cannot fly (delay >= the
    flown controller's margin)."""
    default = run_description.DEFAULT_FORMATION
    base = yaml.safe_load(default.read_text())
    document = derived_formation(base, scenario.uav_ids, scenario.starts, scenario.goals)
    path.write_text(f"# Derived by swarm run from {scenario.name}: a chain in the lateral order of the starts, "
                    f"the settings of {default}\n" + yaml.safe_dump(document, sort_keys=False))
    config = load_config(path)
    margin = delay_margin(config.graph.laplacian, config.gains, config.h)
    flown = leader_follower_margin(config.graph.laplacian, config.formation_gains, config.leader)
    print(f"swarm run: formation derived for {scenario.n_uavs} UAVs ({path}): chain "
          f"{'-'.join(str(a) for a, _ in document['graph']['edges'])}-{document['graph']['edges'][-1][1]}, "
          f"delay margin of the flown controller tau*_LF = {flown.tau:.3f} s (Eq. 16 loop: tau* = "
          f"{margin.tau:.3f} s), configured tau = {config.tau:g} s")
    if not config.tau < flown.tau:
        raise RunError(f"the configured delay tau = {config.tau:g} s ({default}) is not below the delay "
                       f"margin tau*_LF = {flown.tau:.3f} s of the formation controller derived for {scenario.name}")


def check_parameters(description: RunDescription) -> None:
    """Every parameter the description sets, checked against its node's table (ParameterError names it)."""
    tables = parameter_tables()
    for spec in (*description.processes, description.monitor):
        validate(tables[spec.executable], spec.parameters, node=spec.name)


def plan_run(scenario: Scenario, args: argparse.Namespace, discovery_server: str | None = None) -> RunDescription:
    """Check the inputs, prepare the output folder and formation, and describe the run's processes."""
    if args.formation is not None:
        mismatch = formation_mismatch(scenario, args.scenario, Path(args.formation))
        if mismatch:
            raise RunError(mismatch)
    fits = formation_mismatch(scenario, args.scenario, run_description.DEFAULT_FORMATION) is None
    server = discovery_server or os.environ.get("ROS_DISCOVERY_SERVER") or getattr(args, "discovery_address", None)
    description = describe_run(scenario, Path(args.scenario), args, fits, server)
    check_parameters(description)
    description.out.mkdir(parents=True, exist_ok=True)
    if description.derive_formation:
        write_derived_formation(scenario, description.formation)
    elif description.formation != (description.out / "formation.yaml").resolve():
        shutil.copyfile(description.formation, description.out / "formation.yaml")  # the record: which formation flew
    return description
