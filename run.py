"""POLo entry point: ``python run.py [group=option ...] [key=value ...]`` (see conf/, and
``python run.py --help``); the same as ``python -m polo`` and the ``polo`` script
(:mod:`polo.cli`)."""

from polo.cli import main

if __name__ == "__main__":
    main()
