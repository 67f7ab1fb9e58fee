"""``python -m swarm_analysis.bench [NAME] [args]``: the benchmark dispatcher."""

import sys

from swarm_analysis.bench import main

sys.exit(main())
