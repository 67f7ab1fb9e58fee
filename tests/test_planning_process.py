"""The planner node's planning child process: the same plan as in-process, progress, failures, stop."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from swarm_planner.mission import plan_swarm
from swarm_planner.planning_process import PlanningProcess
from world_sim.scenario import load_scenario

SCENARIO2 = load_scenario(Path(__file__).resolve().parents[1] / "config" / "scenario2.yaml")
BUDGET = {"method": "fovppso", "seed": 5, "n_waypoints": 3, "n_particles": 12, "max_iter": 7, "repair_budget": 0.0}


@pytest.fixture(scope="module")
def planning():
    process = PlanningProcess()
    yield process
    process.stop()


def test_child_plans_what_the_node_would_plan_in_process(planning):
    seen = []
    plan = planning.plan(lambda uav_id, info, cost: seen.append((uav_id, info.iteration, cost.fitness)), 3,
                         scenario=SCENARIO2, **BUDGET)
    local = plan_swarm(SCENARIO2, **BUDGET)
    assert [u.uav_id for u in plan.uavs] == [u.uav_id for u in local.uavs]
    for child, here in zip(plan.uavs, local.uavs, strict=True):
        assert np.array_equal(child.waypoints, here.waypoints) and child.cost == here.cost
    # every 3rd iteration and the last one, per UAV, in order, with the best fitness so far
    assert [(uav, iteration) for uav, iteration, _ in seen] == [
        (int(uav), iteration) for uav in SCENARIO2.uav_ids for iteration in (3, 6, 7)]
    last = {uav: fitness for uav, _, fitness in seen}
    assert all(last[u.uav_id] == pytest.approx(u.cost.fitness) for u in plan.uavs)


def test_a_failed_plan_raises_with_the_childs_traceback_and_the_child_serves_on(planning):
    with pytest.raises(RuntimeError, match="unknown method"):
        planning.plan(None, 1, scenario=SCENARIO2, **{**BUDGET, "method": "gradient"})
    assert len(planning.plan(None, 1, scenario=SCENARIO2, **{**BUDGET, "max_iter": 2}).uavs) == SCENARIO2.n_uavs


def test_stop_ends_the_child_and_a_dead_child_is_reported():
    process = PlanningProcess()
    assert _alive(process.pid)
    process.stop()
    assert not _alive(process.pid)
    with pytest.raises(RuntimeError, match="planning process is gone"):
        process.plan(None, 1, scenario=SCENARIO2, **BUDGET)


def test_an_orphaned_child_exits_by_itself():
    """A planner node killed with SIGKILL must not leave its child computing."""
    script = ("import time\nfrom swarm_planner.planning_process import PlanningProcess\n"
              "p = PlanningProcess()\nprint(p.pid, flush=True)\ntime.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and _alive(child):
        time.sleep(0.1)
    assert not _alive(child)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split(") ")[1][0] != "Z"  # a zombie has exited
    except FileNotFoundError:
        return False


def test_a_ctrl_c_of_the_nodes_process_group_leaves_the_child_to_the_node():
    script = ("import signal, threading\nfrom pathlib import Path\n"
              "from swarm_planner.planning_process import PlanningProcess\n"
              "from world_sim.scenario import load_scenario\n"
              "stop = threading.Event()\nsignal.signal(signal.SIGINT, lambda *_: stop.set())\n"
              "p = PlanningProcess()\nprint('ready', flush=True)\nstop.wait(60)\n"
              f"plan = p.plan(None, 1, scenario=load_scenario({str(SCENARIO2.source)!r}), method='pso', seed=0, "
              "n_waypoints=1, n_particles=5, max_iter=1)\n"
              "print('planned', len(plan.uavs), flush=True)\np.stop()\n")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, start_new_session=True)
    assert parent.stdout.readline().strip() == "ready"
    time.sleep(1.0)  # the child is importing: a SIGINT now would have hit it mid-start
    os.killpg(parent.pid, signal.SIGINT)
    out, err = parent.communicate(timeout=60)
    assert parent.returncode == 0 and out.strip() == f"planned {SCENARIO2.n_uavs}", err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
