"""Physical checks of solved gaits, one module per back end (each a list of named
:class:`~spacegaits_ocp.solve.result.Check` values with tolerances)."""
