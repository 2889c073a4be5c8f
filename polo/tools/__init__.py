"""Command-line tools over records and run dirs (``python -m polo.tools.<name>``; each is also
``python scripts/<name>.py``): publishing records, old-against-new and ablation tables, a tuned
row, row times, traces' calibration, record verification, the RL curve. (The probes that build
synthetic scenes, ``scripts/polonet_scaling.py`` and ``scripts/probe_decision.py``, stay scripts:
they use the test fixtures of :mod:`polo.testing`, which no package module imports.)"""

import sys


def error(message: str) -> int:
    """A tool's one-line error on stderr; returns its exit status (2: bad input)."""
    print(f"error: {message}", file=sys.stderr)
    return 2
