"""The experiments: solves composed into the tables and figures of ``results/``.

Each experiment is a sub-command of ``spacegaits`` (``spacegaits_ocp/commands/``) and composes
solves through :mod:`spacegaits_ocp.solve` and :mod:`spacegaits_ocp.records` only (no NLP
internals); a new robot or problem needs no new experiment.

- :mod:`.compare`: the seed's Table II (each cost at k = 0 and with k free), ``spacegaits compare``;
- :mod:`.sweep`: parameter studies (one solve per combination of values), ``spacegaits sweep``;
- :mod:`.studies`: the seed's biped study (Fig. 2 by free collocation and by HZD, the J3 weight,
  the fixed pose), ``spacegaits study``;
- :mod:`.table4`: the seed's quadruped Table 4 and the list of solved quadruped gaits,
  ``spacegaits table4``;
- :mod:`.transcriptions`: free collocation against HZD with closed-loop stability,
  ``spacegaits transcriptions``;
- :mod:`.cases`: stored cases (a case directory read back instead of solved again), shared by
  the sweeps and the studies.
"""
