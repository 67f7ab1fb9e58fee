"""``python -m swarm_analysis.bench.runtime [probe|launch] ...``."""

import sys

from swarm_analysis.bench.runtime.benchmark import main

sys.exit(main())
