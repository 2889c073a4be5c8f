"""``python -m polo ...``: the command line of :mod:`polo.cli` (as ``python run.py ...``)."""

from polo.cli import main

main()
