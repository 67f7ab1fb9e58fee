"""The process conventions every node follows: publish counts, quiet signal handling, a sliced spin,
bounded teardown, and the observer's lower CPU priority."""

import faulthandler
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions


class PublishCounts:
    """Publisher-side message counts per topic (for the reliable topics), printed at shutdown as
    ``published {json}`` so that a recording can be checked against what was sent."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = {}

    def publish(self, publisher, msg) -> None:
        publisher.publish(msg)
        self.counts[publisher.topic_name] = self.counts.get(publisher.topic_name, 0) + 1

    def line(self) -> str:
        return "published " + json.dumps(dict(sorted(self.counts.items())))


TEARDOWN_LIMIT = 5.0  # s a node process may take to tear down (nodes, rclpy context, interpreter exit)
EXIT_AFTER_SIGNAL = 7.0  # s after the stop signal by which a tearing-down process exits (launchers kill at 10 s)
STUCK_AFTER_SIGNAL = 8.0  # s after the stop signal: dump every thread's stack to stderr
_signalled_at: list[float] = []  # monotonic time of the stop signal (node_process), once it came


def bound_teardown(limit: float = TEARDOWN_LIMIT) -> None:
    """Call in a node's final ``finally``: if tearing down then takes longer than ``limit`` s, or runs
    past ``EXIT_AFTER_SIGNAL`` s after the stop signal (a DDS participant that does not let go under
    load; a loaded machine that was slow to leave the spin), say so on stderr and exit with the
    pending code (0 after a clean stop, a SystemExit's code, else 1) instead of waiting for the
    launcher's SIGKILL."""
    if _signalled_at:
        limit = min(limit, max(0.5, EXIT_AFTER_SIGNAL - (time.monotonic() - _signalled_at[0])))
    error = sys.exc_info()[1]
    if isinstance(error, SystemExit):
        code = error.code if isinstance(error.code, int) else 1
    else:
        code = 0 if error is None or isinstance(error, KeyboardInterrupt | ExternalShutdownException) else 1

    def give_up() -> None:
        print(f"teardown unfinished after {limit:.1f} s (ROS/DDS shutdown); exiting with {code}", file=sys.stderr,
              flush=True)
        sys.stdout.flush()
        os._exit(code)

    timer = threading.Timer(limit, give_up)
    timer.daemon = True
    timer.start()


def exit_after_stop(stopping: threading.Event) -> None:
    """In an EventsExecutor process's final ``finally``: after a clean stop (the signal came, no
    exception pending), flush and exit 0 at once, without destroying the nodes' DDS entities.

    That destruction can block for good while holding the GIL (rclpy 7.1.6, Fast DDS; seen twice
    in about thirty loaded group-wide stops: the main thread in ``Node.destroy_node``, no other
    Python thread able to run, so :func:`bound_teardown` cannot act either; cf. the GIL / rmw
    lock inversion of ros2/rclpy#1722). By then the node has published its last messages and
    printed its counters; its peers are stopping too and drop the participant by its lease.
    """
    if stopping.is_set() and sys.exc_info()[1] is None:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)


SPIN_SLICE = 0.1  # s: a stop signal ends the spin within this much wall time


OBSERVER_NICENESS = 5  # the run monitor's scheduling niceness


def yield_to_control_loop(niceness: int = OBSERVER_NICENESS) -> None:
    """Lower the calling thread's CPU priority to ``niceness`` (never raise it), before rclpy starts
    its threads (they inherit it): an observer of a run (the launcher's monitor) takes every state
    too, and with the cores busy it then waits for the nodes of the control loop instead of
    competing with them at each control instant. Not for a node whose receipt times are measured
    (the benchmark's latency probe: niced, it stamps states late). Linux niceness is per thread;
    elsewhere, or if refused, nothing changes."""
    try:
        thread = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, thread, max(niceness, os.getpriority(os.PRIO_PROCESS, thread)))
    except (AttributeError, OSError):
        pass


def init(args: list[str] | None) -> None:
    """``rclpy.init`` without rclpy's signal handlers: :func:`node_process`'s handler stops the spin."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


def spin(nodes: list, stopping: threading.Event, executor=None) -> None:
    """Spin ``nodes`` in ``executor`` (default: an rclpy.experimental.EventsExecutor) in SPIN_SLICE
    slices until ``stopping`` is set (the stop signal) or the context is shut down.

    EventsExecutor costs less CPU per callback than SingleThreadedExecutor (no wait set rebuilt
    per callback); its ``spin()`` would not return on a shutdown (rclpy 7.1.6), hence the slices.
    The stop is synchronous: the main thread leaves the spin between two callbacks, so nodes and
    context are torn down with no callback running and no other thread shutting the context down
    under it (which, with rclpy's own signal handlers, once left a process blocked in its wait set
    and once logged a publish on an invalid context).
    """
    if executor is None:
        from rclpy.experimental import EventsExecutor

        executor = EventsExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        while not stopping.is_set() and executor.context.ok():
            executor.spin_once(timeout_sec=SPIN_SLICE)
    finally:
        executor.shutdown()


@contextmanager
def node_process() -> Iterator[threading.Event]:
    """Wrap a node process's ``main``: the first SIGINT/SIGTERM stops it quietly with exit 0, later ones are ignored.

    Enter it before :func:`init` (rclpy without its own signal handlers) and spin with
    :func:`spin`: the handler only sets the event it yields, and the spin ends at its next
    slice; the main thread then tears down. From the first signal on, SIGINT and SIGTERM are
    ignored, so a second one (``ros2 launch`` forwards SIGINT after the terminal already sent it
    to the whole process group) can no longer interrupt the teardown: bags get closed, counters
    printed. Errors rclpy raises because its context was shut down under a callback are expected
    then and swallowed; before any signal they propagate. Check the event after ``init`` (a
    signal before it is not lost). A process still alive ``STUCK_AFTER_SIGNAL`` s after the
    signal writes every thread's stack to stderr (its log).
    """
    stopping = threading.Event()

    def on_signal(_signum: int, _frame: object) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        _signalled_at[:] = [time.monotonic()]
        stopping.set()  # the spin ends at its next slice; shutting rclpy down here, re-entrantly inside
        # whatever the main thread was doing, can deadlock on the context's lock (seen: a SIGKILLed agent)
        faulthandler.dump_traceback_later(STUCK_AFTER_SIGNAL)  # a process about to be SIGKILLed says where

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stopping
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if not stopping.is_set():
            raise
    finally:
        if not stopping.is_set():
            for sig, handler in previous.items():
                signal.signal(sig, handler)
