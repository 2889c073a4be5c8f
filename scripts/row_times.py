"""Runs ``python -m polo.tools.row_times`` (the tool and its text live there)."""

import sys

from polo.tools.row_times import main

if __name__ == "__main__":
    sys.exit(main())
