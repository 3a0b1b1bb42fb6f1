"""``python -m spacegaits_ocp`` runs the ``spacegaits`` command line."""

from spacegaits_ocp.cli import run

run()
