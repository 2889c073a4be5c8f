"""Runs ``python -m polo.tools.verify_records`` (the tool and its text live there)."""

import sys

from polo.tools.verify_records import main

if __name__ == "__main__":
    sys.exit(main())
