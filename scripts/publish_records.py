"""Runs ``python -m polo.tools.publish_records`` (the tool and its text live there)."""

import sys

from polo.tools.publish_records import main

if __name__ == "__main__":
    sys.exit(main())
