"""A contact phase of a model: the CasADi Functions a transcription consumes.

Every Function has named inputs and outputs and no free symbols, so that the
transcription never needs to know which robot it is transcribing (as rockit's
``Stage._ode``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca


@dataclass(frozen=True)
class Phase:
    """Equations of one contact phase.

    Attributes
    ----------
    name : str
        Phase name, written to the ``phase`` column of ``trajectory.csv``.
    ode : casadi.Function
        ``ode(x, u, p) -> xdot``: explicit state derivative, shapes (nx,), (nu,), (np,) -> (nx,).
    residual : casadi.Function
        ``residual(x, xdot, u, p) -> res``: implicit form, ``res = 0`` iff
        ``xdot = ode(x, u, p)``; written without inverting the mass matrix.
    outputs : casadi.Function
        ``outputs(x, xdot, u, p) -> (named outputs)``: forces, positions and
        powers for constraints and output files.
    energy : casadi.Function
        ``energy(x, p) -> (kinetic, potential_gravity, potential_spring)`` [J].
    state_names, input_names, param_names : tuple of str
        Names of the entries of x, u and p (the CSV column names).
    """

    name: str
    ode: ca.Function
    residual: ca.Function
    outputs: ca.Function
    energy: ca.Function
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    param_names: tuple[str, ...]
    extras: dict = field(default_factory=dict)

    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def nu(self) -> int:
        return len(self.input_names)

    @property
    def np(self) -> int:
        return len(self.param_names)

    @property
    def output_names(self) -> list[str]:
        return self.outputs.name_out()

    def output_sizes(self) -> dict[str, int]:
        return {n: self.outputs.size1_out(i) for i, n in enumerate(self.outputs.name_out())}


@dataclass(frozen=True)
class ImplicitTransition:
    """A transition whose post-event state is defined implicitly: by variables of its own and a
    residual that vanishes on them (e.g. a plastic impact, solved for the post-impact
    velocities and the ground impulse), instead of an explicit map ``x_post = Delta(x, p)``.

    Attributes
    ----------
    name : str
        Prefix of the transition's variable blocks and residual (``"impact"``).
    variables : tuple of (str, int)
        Name and size of each of its own variables, in order (e.g. ``("dqe_plus", 7)``).
    residual : casadi.Function
        ``residual(x, *variables, p) -> res``: zero where the variables are the transition's
        outcome from the pre-event state x.
    post : casadi.Function
        ``post(x, *variables) -> (x_post, ...)``: the post-event state (its first output) and
        any further named outputs (e.g. a lifted foot's velocity).
    """

    name: str
    variables: tuple[tuple[str, int], ...]
    residual: ca.Function
    post: ca.Function
