#!/usr/bin/env bash
# Container entry point: the built workspace sourced, then the closed-loop sweep with the given arguments.
set -eo pipefail
source /ws/install/setup.bash
cd /ws
exec python3 -m swarm_analysis.sweep "$@"
