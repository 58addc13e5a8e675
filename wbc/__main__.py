"""``python -m wbc``: the ``wbc`` command line (:mod:`wbc.tools.cli`)."""

from .tools.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
