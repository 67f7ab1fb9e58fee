"""The unmodified launcher, wrapped for the benchmark: a longer start-up timeout and a stop file."""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path
from typing import Any

from swarm_bringup.cli_args import positive_float

# ---- the launcher, wrapped ---------------------------------------------------------------------

def launch_main(argv: list[str]) -> int:
    """``launch [--startup-timeout S] [--stop-file F] LAUNCHER_ARGS...``: the unmodified launcher, wrapped.

    * ``--startup-timeout S`` is passed on to the launcher (120 s of wall time for the first plan and
      simulated second by default): a 100-UAV start on a busy 2-core machine takes longer.
    * ``--stop-file F`` ends the run as an interrupt would, when F appears: the monitor's
      ``interrupted`` flag is set, so it stops everything and writes summary.json (exit code 130).
    """
    parser = argparse.ArgumentParser(prog="swarm bench runtime launch", add_help=False)
    parser.add_argument("--startup-timeout", type=positive_float, default=None)
    parser.add_argument("--stop-file", type=Path, default=None)
    options, rest = parser.parse_known_args(argv)
    from swarm_bringup import launcher, run_monitor

    if options.startup_timeout is not None:
        rest = [*rest, "--startup-timeout", f"{options.startup_timeout:g}"]
    if options.stop_file is not None:
        original, stop_file = run_monitor.monitor_run, options.stop_file

        def monitor_run(*args: Any, interrupted: dict, **kwargs: Any) -> Any:
            done = threading.Event()

            def watch() -> None:
                while not done.wait(0.2):
                    if stop_file.exists():
                        interrupted["signal"] = signal.SIGINT
                        return

            threading.Thread(target=watch, daemon=True).start()
            try:
                return original(*args, interrupted=interrupted, **kwargs)
            finally:
                done.set()

        run_monitor.monitor_run = monitor_run
    return launcher.main(rest)


