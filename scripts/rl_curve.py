"""Runs ``python -m polo.tools.rl_curve`` (the tool and its text live there)."""

import sys

from polo.tools.rl_curve import main

if __name__ == "__main__":
    sys.exit(main())
