"""Planning off the planner node's GIL: ``plan_swarm`` in one long-lived child process.

In the node's own interpreter a plan shares the GIL with every callback the node serves (states,
obstacles, the replan service), which made in-node plans several times slower than the same plan
offline and delayed those callbacks by whole optimizer iterations. The child
(``python -m swarm_planner.planning_process``) is started once and reused for every plan; it runs
one BLAS thread with a heap-keeping allocator (process_tuning). Requests and replies are pickled
over its stdin and stdout (its own prints go to stderr, the node's log). The optimizer's
per-iteration progress is forwarded as it happens (every ``stride``-th iteration and the last), so
the node streams /swarm/planner_progress as before. Same inputs, same seed: the same plan as
in-process.

The child runs in its own process group, so a Ctrl-C of the terminal's process group (or of a
``ros2 launch`` that signals the node) reaches only the node, which stops the child. The child
also ends by itself once the node is gone: at the end of its input, or at the next optimizer
iteration (a SIGKILLed node leaves no orphan computing on).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import traceback
from collections.abc import Callable
from typing import Any, BinaryIO

from swarm_planner.mission.planning import SwarmPlan

Progress = Callable[[int, Any, Any], None]


class PlanningProcess:
    """A child process that runs ``plan_swarm(**kwargs)`` on request (see the module docstring)."""

    def __init__(self) -> None:
        self._process = subprocess.Popen([sys.executable, "-m", "swarm_planner.planning_process"],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, process_group=0,
                                         env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})

    @property
    def pid(self) -> int:
        return self._process.pid

    def plan(self, progress: Progress | None, stride: int, **kwargs: Any) -> SwarmPlan:
        """``plan_swarm(**kwargs)`` in the child; ``progress(uav_id, info, cost)`` on every ``stride``-th
        iteration of each UAV (and its last). RuntimeError if the plan failed (with the child's
        traceback) or the child is gone."""
        requests, replies = self._process.stdin, self._process.stdout
        assert requests is not None and replies is not None  # (both are pipes: Popen(stdin=PIPE, stdout=PIPE))
        try:
            pickle.dump((kwargs, stride if progress is not None else 0), requests)
            requests.flush()
            while True:
                kind, payload = pickle.load(replies)
                if kind == "progress":
                    assert progress is not None  # (the child sends progress only when stride > 0)
                    progress(*payload)
                elif kind == "plan":
                    return payload
                else:
                    raise RuntimeError(f"planning failed in the planning process:\n{payload}")
        except (EOFError, OSError, ValueError, pickle.UnpicklingError) as error:  # ValueError: pipe closed by stop
            raise RuntimeError(f"the planning process is gone (exit code {self._process.poll()}): "
                               f"{error!r}") from None

    def stop(self, timeout: float = 2.0) -> None:
        """End the child at once (a plan in progress is abandoned)."""
        if self._process.poll() is None:
            self._process.terminate()
        try:
            self._process.wait(timeout)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait(timeout)
        for pipe in (self._process.stdin, self._process.stdout):
            try:
                if pipe is not None:
                    pipe.close()
            except OSError:  # a request still buffered for a dead child
                pass


def serve(requests: BinaryIO, replies: BinaryIO) -> None:
    """The child's loop: one plan per request, its progress and the plan (or the traceback) as replies."""
    from swarm_planner.process_tuning import tune_compute_process

    tune_compute_process()
    parent = os.getppid()
    while True:
        try:
            kwargs, stride = pickle.load(requests)
        except EOFError:  # the node closed the pipe or is gone
            return
        reply: tuple[str, Any]
        try:
            reply = ("plan", _plan(kwargs, stride, replies, parent))
        except Exception:  # reported to the node, which logs it and keeps its current plan
            reply = ("error", traceback.format_exc())
        _send(replies, reply)


def _plan(kwargs: dict[str, Any], stride: int, replies: BinaryIO, parent: int) -> SwarmPlan:
    """One plan_swarm run; its progress (stride > 0) goes to ``replies``; exits if the parent is gone."""
    from swarm_planner.mission.planning import plan_swarm

    iterations = kwargs["max_iter"]

    def forward(uav_id: int, info: Any, cost: Any) -> None:
        if os.getppid() != parent:
            os._exit(0)
        if info.iteration % stride == 0 or info.iteration == iterations:
            _send(replies, ("progress", (uav_id, info, cost)))

    return plan_swarm(**kwargs, progress=forward if stride > 0 else None)


def _send(replies: BinaryIO, reply: tuple[str, Any]) -> None:
    pickle.dump(reply, replies)
    replies.flush()


if __name__ == "__main__":
    protocol_out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # stray prints must not corrupt the replies
    try:
        serve(sys.stdin.buffer, protocol_out)
    except BrokenPipeError:  # the node is gone
        pass
