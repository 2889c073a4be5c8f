"""Runs ``python -m polo.tools.trace_calibration`` (the tool and its text live there)."""

import sys

from polo.tools.trace_calibration import main

if __name__ == "__main__":
    sys.exit(main())
