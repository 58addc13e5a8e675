"""``python -m wbc``: the ``wbc`` command line (:mod:`wbc.cli`)."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
