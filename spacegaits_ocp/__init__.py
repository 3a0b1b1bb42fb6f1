"""spacegaits_ocp: energy-optimal gaits for compliant legged robots.

Symbolic CasADi models (``models/``), multiphase direct-collocation NLPs solved
with IPOPT (``transcription/``), hybrid forward simulation (``simulate/``),
Hildebrand gait analysis (``analysis/``) and a command line (``cli``).
"""

__version__ = "0.1.0"
