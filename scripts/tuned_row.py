"""Runs ``python -m polo.tools.tuned_row`` (the tool and its text live there)."""

import sys

from polo.tools.tuned_row import main

if __name__ == "__main__":
    sys.exit(main())
