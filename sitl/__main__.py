"""``python -m sitl``: the simulator process (the ``sitl`` console script), the one way the
ground station starts the built-in SITL."""

from sitl.cli import main

raise SystemExit(main())
