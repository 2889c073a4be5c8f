"""Runs ``python -m polo.tools.stall_ablation`` (the tool and its text live there)."""

import sys

from polo.tools.stall_ablation import main

if __name__ == "__main__":
    sys.exit(main())
