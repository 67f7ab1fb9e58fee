"""``./scripts/swarm demo``: scenario 2 with FO-VPPSO through every node, recorded, then its report.

The run is the bring-up launcher's ``run`` (swarm_bringup.launcher); the report is built from
the recorded bag (swarm_analysis.report). A new demo replaces the previous demo's bag and report.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from swarm_analysis.report import make_report
from swarm_bringup import CONFIG_DIR, launcher
from swarm_bringup.cli_args import speed_factor, tcp_port
from swarm_bringup.run_options import FOXGLOVE_PORT
from world_sim.scenario import ScenarioError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarm demo",
                                     description="Scenario 2 with FO-VPPSO, recorded, then the report.")
    parser.add_argument("--out", type=Path, default=Path("results/demo"), help="output folder (default results/demo)")
    parser.add_argument("--rtf", type=speed_factor, default=None, metavar="N|max",
                        help="speed cap of the lockstep run (default max: as fast as the nodes allow)")
    parser.add_argument("--foxglove", nargs="?", const=FOXGLOVE_PORT, type=tcp_port, default=None,
                        metavar="PORT", help=f"serve a Foxglove live view (default port {FOXGLOVE_PORT})")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    bag = args.out / "bag"
    if bag.exists():  # the demo's own output: a new demo replaces it
        print(f"swarm demo: replacing the previous demo bag and report in {args.out}")
        shutil.rmtree(bag)
        shutil.rmtree(args.out / "report", ignore_errors=True)
    speed = [] if args.rtf is None else ["--rtf", "max" if args.rtf == 0 else str(args.rtf)]
    foxglove = [] if args.foxglove is None else ["--foxglove", str(args.foxglove)]
    run_args = launcher.build_parser().parse_args(["run", str(CONFIG_DIR / "scenario2.yaml"), "--record", str(args.out),
                                                   "--algorithm", "fovppso", *speed, *foxglove])
    try:
        code = launcher.run(run_args)
    except ScenarioError as error:
        print(f"swarm: {error}", file=sys.stderr)
        return 2
    if bag.exists():
        report_dir = make_report(bag, args.out / "report")
        print(f"swarm demo: report in {report_dir}")
    return code


if __name__ == "__main__":
    sys.exit(main())
