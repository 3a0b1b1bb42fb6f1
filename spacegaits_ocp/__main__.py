"""``python -m spacegaits_ocp`` runs the ``spacegaits`` command line."""

import sys

from spacegaits_ocp.cli import main

sys.exit(main())
