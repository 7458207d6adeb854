"""One module per ``festvis`` command; see :mod:`festvis.cli` for the protocol."""
