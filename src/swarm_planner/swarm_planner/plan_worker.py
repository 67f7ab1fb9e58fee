"""The planner node's worker thread: runs one :class:`PlanJob` at a time in the planning child process.

Ownership: the thread owns the :class:`~swarm_planner.planning_process.PlanningProcess` (only it talks to
the child) and nothing of the node. Jobs come in through a queue; every optimizer progress report and
the job's result go out, as frozen records, through another queue, each followed by a call of ``wake``
(the node's guard condition: the executor then drains :meth:`PlanWorker.outputs` in a callback and
applies them). :meth:`PlanWorker.stop` (main thread, at teardown) ends the child, which ends a plan in
progress; the thread then exits without reporting.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any, Protocol

from swarm_planner.plan_jobs import PlanJob, PlanProgress, PlanResult


class Planning(Protocol):
    """What the worker needs of a planning process."""

    def plan(self, progress: Callable[[int, Any, Any], None] | None, stride: int, **kwargs: Any) -> Any: ...

    def stop(self) -> None: ...


class PlanWorker:
    """A thread that plans the jobs it is given, in order (see the module docstring).

    ``clock``: wall seconds (the node's wall clock), to time each plan."""

    def __init__(self, wake: Callable[[], None], clock: Callable[[], float], planning: Planning | None = None) -> None:
        if planning is None:
            from swarm_planner.planning_process import PlanningProcess

            planning = PlanningProcess()
        self._wake, self._clock, self._planning = wake, clock, planning
        self._jobs: queue.SimpleQueue[PlanJob | None] = queue.SimpleQueue()
        self._outputs: queue.SimpleQueue[PlanProgress | PlanResult] = queue.SimpleQueue()
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name="planner-worker", daemon=True)
        self._thread.start()

    def submit(self, job: PlanJob) -> None:
        """Plan ``job`` after the jobs before it."""
        self._jobs.put(job)

    def outputs(self) -> list[PlanProgress | PlanResult]:
        """Every progress report and result handed over since the last call, in order."""
        drained = []
        while True:
            try:
                drained.append(self._outputs.get_nowait())
            except queue.Empty:
                return drained

    def stop(self, timeout: float = 2.0) -> None:
        """End the planning process (a plan in progress is abandoned) and the thread."""
        self._stopping.set()
        self._jobs.put(None)
        self._planning.stop()
        self._thread.join(timeout)

    def _run(self) -> None:
        while (job := self._jobs.get()) is not None:
            began = self._clock()
            try:
                plan = self._planning.plan(lambda uav_id, info, cost: self._progress(job, uav_id, info, cost),
                                           job.stride, **job.kwargs)
            except Exception as error:  # a failed plan must not end the worker: reported, the node keeps its plan
                if self._stopping.is_set():
                    return  # the planning process was ended by stop()
                self._hand_over(PlanResult(job, None, self._clock() - began, repr(error)))
            else:
                self._hand_over(PlanResult(job, plan, self._clock() - began))

    def _progress(self, job: PlanJob, uav_id: int, info: Any, cost: Any) -> None:
        """One reported iteration (optim.IterationInfo, mission.PathCost) as a record."""
        self._hand_over(PlanProgress(
            job.plan_id, int(uav_id), job.algorithm, int(info.iteration), job.iterations, float(info.best_fun),
            float(cost.length), float(cost.f_tr), float(cost.f_co), float(cost.constraint_penalty),
            float(info.beta)))

    def _hand_over(self, output: PlanProgress | PlanResult) -> None:
        if not self._stopping.is_set():
            self._outputs.put(output)
            self._wake()
