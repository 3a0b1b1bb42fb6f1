"""Hybrid forward simulation of solved quadruped gaits (seed 001 section 5.4.1).

Modules, top (entry points) to bottom:

``run``         :func:`simulate_gait`, :func:`design_stride_feedback`, :func:`simulate_reference`
                (a run on a terrain file) and :func:`terrain_profile`: start to report.
``files``       simulation.csv, simulation.json and the plots of a run.
``hybrid``      :class:`QuadrupedHybridSimulator`, the event-driven integrator.
``records``     :class:`StrideRecord`, :class:`SlipReport`, :class:`HybridSimulationResult`.
``return_map``  :class:`ReturnMap` and the numerical linearisation of the apex-to-apex map.
``run_output``  :class:`RunOutput`, the raw output of a run and its sampled motion.
``state``       :class:`HybridState`, :class:`FootOnSoil`: what a run carries between events.
``settings``    :class:`SimulationSettings`.
``dynamics``    the per-phase numeric Functions (rigid ground, a foot mass on a soil).

The controllers and the reference stride they follow are models:
:mod:`spacegaits_ocp.models.quadruped_controllers`, :mod:`spacegaits_ocp.models.quadruped_reference`.
"""
