"""Runs ``python -m polo.tools.probe_decision`` (the tool and its text live there)."""

import sys

from polo.tools.probe_decision import main

if __name__ == "__main__":
    sys.exit(main())
