"""One module a ``combined-control`` verb (see :mod:`sim.cli`)."""
