"""The planner node's worker thread with a stand-in planning process: jobs in order, progress and results
handed over as records with a wake-up each, failures reported, a stop abandons the plan in progress."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import pytest

from swarm_planner.plan_jobs import PlanJob, PlanProgress, PlanResult
from swarm_planner.plan_worker import PlanWorker


def _job(plan_id: int, **kwargs) -> PlanJob:
    return PlanJob(plan_id, "initial", (0, 1), 0.0, True, 2, {"method": "pso", "max_iter": 4, **kwargs})


class FakePlanning:
    """Reports two iterations per call, then returns kwargs["answer"], raises kwargs["error"] or blocks."""

    def __init__(self) -> None:
        self.release, self.stopped = threading.Event(), False

    def plan(self, progress, stride, **kwargs):
        assert stride == 2
        for iteration in (2, 4):
            progress(1, SimpleNamespace(iteration=iteration, best_fun=10.0 - iteration, beta=0.5),
                     SimpleNamespace(length=100.0, f_tr=1.0, f_co=2.0, constraint_penalty=0.0))
        if "block" in kwargs:
            self.release.wait(10)
            raise RuntimeError("the planning process is gone")
        if "error" in kwargs:
            raise kwargs["error"]
        return kwargs["answer"]

    def stop(self) -> None:
        self.stopped = True
        self.release.set()


class Wakes:
    def __init__(self) -> None:
        self.count, self.event = 0, threading.Event()

    def __call__(self) -> None:
        self.count += 1
        self.event.set()


@pytest.fixture
def worker():
    wakes, planning = Wakes(), FakePlanning()
    ticks = iter(range(100))
    worker = PlanWorker(wakes, lambda: float(next(ticks)), planning)
    yield worker, wakes, planning
    worker.stop()


def _collect(worker, wakes, count: int) -> list:
    outputs = []
    while len(outputs) < count:
        assert wakes.event.wait(10)
        wakes.event.clear()
        outputs += worker.outputs()
    return outputs


def test_jobs_are_planned_in_order_with_their_progress_before_their_result(worker):
    worker, wakes, _ = worker
    worker.submit(_job(0, answer="plan A"))
    worker.submit(_job(1, answer="plan B"))
    outputs = _collect(worker, wakes, 6)
    assert [type(o) for o in outputs] == [PlanProgress, PlanProgress, PlanResult] * 2
    assert outputs[0] == PlanProgress(0, 1, "pso", 2, 4, 8.0, 100.0, 1.0, 2.0, 0.0, 0.5)
    assert outputs[2] == PlanResult(outputs[2].job, "plan A", 1.0) and outputs[2].job.plan_id == 0
    assert outputs[5].plan == "plan B" and outputs[5].job.plan_id == 1 and wakes.count == 6
    assert worker.outputs() == []


def test_a_failed_plan_is_reported_and_the_worker_plans_on(worker):
    worker, wakes, _ = worker
    worker.submit(_job(0, error=ValueError("bad")))
    worker.submit(_job(1, answer="plan"))
    outputs = _collect(worker, wakes, 6)
    assert outputs[2].plan is None and outputs[2].error == "ValueError('bad')"
    assert outputs[5].plan == "plan"


def test_a_stop_abandons_the_plan_in_progress_without_a_report():
    wakes, planning = Wakes(), FakePlanning()
    worker = PlanWorker(wakes, lambda: 0.0, planning)
    worker.submit(_job(0, block=True))
    _collect(worker, wakes, 2)  # the progress before the block
    worker.stop()
    assert planning.stopped and not worker._thread.is_alive() and worker.outputs() == []


def test_by_default_the_worker_plans_in_the_planning_child_process():
    import time
    from pathlib import Path

    from world_sim.scenario import load_scenario

    scenario = load_scenario(Path(__file__).resolve().parents[1] / "config" / "scenario1.yaml")
    wakes = Wakes()
    worker = PlanWorker(wakes, time.monotonic)
    try:
        worker.submit(PlanJob(0, "initial", tuple(int(i) for i in scenario.uav_ids), 0.0, True, 1, {
            "scenario": scenario, "method": "pso", "seed": 0, "n_waypoints": 1, "n_particles": 5, "max_iter": 1}))
        outputs = _collect(worker, wakes, scenario.n_uavs + 1)
        assert [o.uav_id for o in outputs[:-1]] == [int(i) for i in scenario.uav_ids]
        assert len(outputs[-1].plan.uavs) == scenario.n_uavs and outputs[-1].wall > 0
    finally:
        worker.stop()
