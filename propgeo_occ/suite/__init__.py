"""The built-in validation suite: cases with closed forms, the engines compared on them, the
run behind ``propgeo validate`` (no PATH), and the ``reference/`` records."""
