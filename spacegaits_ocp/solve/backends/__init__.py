"""The registry of solve back ends, by (model family, transcription method).

The family is the model name up to its first underscore (``quadruped_sagittal`` ->
``quadruped``).  A new robot is a model file, its phase sequence and a back end registered
here; the driver (:mod:`spacegaits_ocp.solve.driver`) serves them all.
"""

from __future__ import annotations

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.solve.backends.base import Backend
from spacegaits_ocp.solve.backends.biped import BipedCollocation
from spacegaits_ocp.solve.backends.hzd import BipedHZD
from spacegaits_ocp.solve.backends.quadruped import Quadruped

#: Back-end classes by (model family, transcription method).
BACKENDS: dict[tuple[str, str], type[Backend]] = {
    ("biped", "collocation"): BipedCollocation,
    ("biped", "hzd"): BipedHZD,
    ("quadruped", "collocation"): Quadruped,
}
_INSTANCES: dict[str, Backend] = {}


def backend_named(name: str) -> Backend:
    """The back end registered under ``name`` (one instance per process: its model Functions
    are built once)."""
    if name not in _INSTANCES:
        classes = {cls.name: cls for cls in BACKENDS.values()}
        _INSTANCES[name] = classes[name]()
    return _INSTANCES[name]


def backend_for(problem) -> Backend:
    """The back end of a problem; an unsupported transcription is an :class:`InputError`."""
    family = problem.model.split("_")[0]
    method = problem["transcription"]["method"]
    cls = BACKENDS.get((family, method))
    if cls is None:
        raise InputError(str(problem.path or "<problem>"), "transcription.method", method,
                         f"for model {problem.model!r}: one of "
                         + ", ".join(repr(m) for f, m in BACKENDS if f == family))
    return backend_named(cls.name)


__all__ = ["BACKENDS", "Backend", "backend_for", "backend_named"]
