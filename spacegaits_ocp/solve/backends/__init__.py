"""The registry of solve back ends, by (model family, transcription method).

The family is the model name up to its first underscore (``quadruped_sagittal`` ->
``quadruped``).  A new robot is a model file, its phase sequence and a back end registered
here; the driver (:mod:`spacegaits_ocp.solve.driver`) serves them all.  A back end's module is
imported when the back end is first used: solving one model does not load the others' models,
checks and the libraries those need.
"""

from __future__ import annotations

import importlib
from typing import NamedTuple

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.solve.backends.base import Backend


class Registered(NamedTuple):
    """A back end: its name (``Backend.name``) and where its class is."""

    name: str
    module: str
    cls: str


#: Back ends by (model family, transcription method).
BACKENDS: dict[tuple[str, str], Registered] = {
    ("biped", "collocation"): Registered("biped-collocation", "spacegaits_ocp.solve.backends.biped",
                                         "BipedCollocation"),
    ("biped", "hzd"): Registered("biped-hzd", "spacegaits_ocp.solve.backends.hzd", "BipedHZD"),
    ("quadruped", "collocation"): Registered("quadruped", "spacegaits_ocp.solve.backends.quadruped", "Quadruped"),
}
_INSTANCES: dict[str, Backend] = {}


def backend_named(name: str) -> Backend:
    """The back end registered under ``name`` (one instance per process: its model Functions
    are built once)."""
    if name not in _INSTANCES:
        entry = next((r for r in BACKENDS.values() if r.name == name), None)
        if entry is None:
            raise KeyError(f"no back end named {name!r}: one of {', '.join(r.name for r in BACKENDS.values())}")
        cls = getattr(importlib.import_module(entry.module), entry.cls)
        if cls.name != name:
            raise RuntimeError(f"{entry.module}.{entry.cls}.name is {cls.name!r}, registered as {name!r}")
        _INSTANCES[name] = cls()
    return _INSTANCES[name]


def backend_for(problem) -> Backend:
    """The back end of a problem; an unsupported transcription is an :class:`InputError`."""
    family = problem.model.split("_")[0]
    method = problem["transcription"]["method"]
    entry = BACKENDS.get((family, method))
    if entry is None:
        raise InputError(str(problem.path or "<problem>"), "transcription.method", method,
                         f"for model {problem.model!r}: one of "
                         + ", ".join(repr(m) for f, m in BACKENDS if f == family))
    return backend_named(entry.name)


__all__ = ["BACKENDS", "Backend", "Registered", "backend_for", "backend_named"]
