"""Runs ``python -m polo.tools.give_up`` (the tool and its text live there)."""

import sys

from polo.tools.give_up import main

if __name__ == "__main__":
    sys.exit(main())
