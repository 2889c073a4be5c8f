"""Runs ``python -m polo.tools.old_new`` (the tool and its text live there)."""

import sys

from polo.tools.old_new import main

if __name__ == "__main__":
    sys.exit(main())
