"""Runs ``python -m polo.tools.polonet_scaling`` (the tool and its text live there)."""

import sys

from polo.tools.polonet_scaling import main

if __name__ == "__main__":
    sys.exit(main())
