"""A 3D stride started from the optimum of its sagittal equivalent.

Each sagittal VLeg is a pair of 3D legs (``rear``: LH and RH, ``front``: LF and RF) with twice
one leg's mass, inertia, stiffness, damping and torque bound; the body's pitch inertia is the
sagittal I.  A 3D sequence made of pair phases (``LH_RH``, ``LF_RF``, ``LH_LF_RH_RF``,
``flight``: the bound, the pronk) has a sagittal equivalent on the same mesh; its optimum, mapped
by :func:`~spacegaits_ocp.transcription.quadruped.guess.guess_from_sagittal`, is a feasible 3D
stride (left-right symmetric) with the same seed cost and J2 and half the J1.  For J1 that
symmetric stride is also stationary in 3D when the symmetric optimum is: by the mirror symmetry
the gradient has no antisymmetric part, and splitting a VLeg torque equally minimises the sum of
squares.  A planar solve takes seconds where a 3D one from the SLIP-like guess takes minutes.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.quadruped_sagittal import SagittalParameters
from spacegaits_ocp.transcription.quadruped.guess import SAGITTAL_PAIRS, guess_from_sagittal
from spacegaits_ocp.transcription.quadruped.nlp import QuadrupedGaitOCP
from spacegaits_ocp.transcription.quadruped.result import QuadrupedGaitResult

#: The sagittal phase of each 3D phase that a VLeg pair can stand for.
SAGITTAL_PHASES = {"flight": "flight", "LH_RH": "rear_stance", "LF_RF": "front_stance",
                   "LH_LF_RH_RF": "double_stance"}


def sagittal_sequence(sequence, source: str = "command line", key: str = "phases") -> tuple[str, ...]:
    """The sagittal phases of a 3D sequence of pair phases; another phase raises :class:`InputError`."""
    for name in sequence:
        if name not in SAGITTAL_PHASES:
            raise InputError(source, key, name, "with a sagittal start, phases among "
                             + ", ".join(SAGITTAL_PHASES) + " (each foot pair moving as one VLeg, e.g. the bound "
                             "or the pronk)")
    return tuple(SAGITTAL_PHASES[n] for n in sequence)


def sagittal_parameters(gait) -> SagittalParameters:
    """The sagittal robot of a 3D OCP's parameters (each VLeg a pair of its legs)."""
    p = gait.params
    return SagittalParameters(m=p.m, I=p.I_pitch, m_l=2.0 * p.m_l, I_l=2.0 * p.I_l, l_l=p.l_l, k=2.0 * p.k,
                              c=2.0 * p.c, l0_rear=p.l0, l0_front=p.l0, d=p.d, g=p.g, phi=p.phi, mu=p.mu)


def sagittal_equivalent(gait) -> QuadrupedGaitOCP:
    """The sagittal OCP of a 3D OCP ``gait`` (model ``"3d"``): the same gait constraints, cost,
    design bounds (stiffness doubled) and mesh, each VLeg a pair of 3D legs."""
    s = gait.settings
    fractions = {j: np.asarray(st.fractions, float) for j, st in enumerate(gait.ocp.setups)}
    k0, l00, d0 = s.design_start
    settings = dataclasses.replace(
        s, model="sagittal", phases=sagittal_sequence(gait.sequence, gait.source),
        torque_max=2.0 * s.torque_max, stiffness_bounds=tuple(2.0 * b for b in s.stiffness_bounds),
        design_start=(2.0 * k0, l00, d0), fractions=fractions,
        ground_compliance=None if s.ground_compliance is None else tuple(2.0 * v for v in s.ground_compliance),
        ipopt=dict(s.ipopt))
    return QuadrupedGaitOCP(settings, sagittal_parameters(gait), source=gait.source)


def start_from_sagittal(gait) -> tuple[np.ndarray, QuadrupedGaitResult]:
    """(decision vector of ``gait``, the sagittal optimum it maps): the sagittal equivalent
    (:func:`sagittal_equivalent`) solved from its default guess and mapped onto the 3D robot.
    A sagittal solve that fails still gives its last iterate (IPOPT's status is in the result)."""
    planar = sagittal_equivalent(gait)
    res = planar.solve()
    return guess_from_sagittal(gait, planar, res), res


__all__ = ["SAGITTAL_PAIRS", "SAGITTAL_PHASES", "sagittal_equivalent", "sagittal_parameters", "sagittal_sequence",
           "start_from_sagittal"]
