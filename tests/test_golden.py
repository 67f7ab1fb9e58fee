"""Full paper-scenario flights against the summaries recorded before issue #23's refactor (by hand).

The lockstep tests compare their 40 s / 200 s runs with tests/data/golden in CI; the full flights
(scenario 1: 647 s simulated, scenario 2 with its replan) take minutes each, so they run only with
``SWARM_FULL_GOLDEN=1 ./scripts/swarm test tests/test_golden.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from conftest import REPO
from test_lockstep import assert_golden

pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.skipif(not os.environ.get("SWARM_FULL_GOLDEN"), reason="full flights: SWARM_FULL_GOLDEN=1")]


@pytest.mark.parametrize("name", ["scenario1-full", "scenario2-full"])
def test_a_full_flight_is_the_one_recorded_before_the_refactor(tmp_path, name):
    command = json.loads((REPO / "tests" / "data" / "golden" / f"{name}.json").read_text())["command"].split()
    assert command[:3] == ["./scripts/swarm", "run", command[2]]
    result = subprocess.run([sys.executable, "-m", "swarm_bringup.launcher", "run", *command[2:], "--out",
                             str(tmp_path)], cwd=REPO, capture_output=True, text=True, timeout=3600)
    assert result.returncode in (0, 1), result.stdout[-2000:] + result.stderr[-2000:]
    assert_golden(json.loads((tmp_path / "summary.json").read_text()), name)
