"""``python -m sim.worlds``: describe the registered worlds (``--write-default`` regenerates the default)."""

from .registry import main

raise SystemExit(main())
