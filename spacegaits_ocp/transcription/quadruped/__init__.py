"""Periodic quadruped gaits (sagittal or coronal virtual-leg model) as a multiphase NLP.

Modules:

``nlp``       :class:`QuadrupedGaitOCP`, the NLP (its Notation: symbols, shapes, the order
              of the decision vector, constraints, costs), :func:`solve_gait`, :func:`solve_bound`.
``settings``  :class:`QuadrupedGaitSettings`, the named sequences :data:`SEQUENCES` /
              :data:`CORONAL_SEQUENCES` and the seed's bounds.
``guess``     initial guesses: :class:`GuessShape` (SLIP-like), a solution on another mesh.
``result``    :class:`QuadrupedGaitResult`.
"""
