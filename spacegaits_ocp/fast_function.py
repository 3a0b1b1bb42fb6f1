"""Fast numeric evaluation of a CasADi Function from numpy (simulators, checks, controllers).

A plain ``fn(x, u, p)`` call converts every argument to a ``DM`` and costs about
60 us on this machine; :meth:`casadi.Function.buffer` evaluates into
preallocated numpy arrays in about 3 us.  :class:`FastFunction` wraps that.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

import casadi as ca
import numpy as np


class FastFunction:
    """Buffered evaluation of a dense-input, dense-output CasADi Function.

    Parameters
    ----------
    fn : casadi.Function
        A Function with dense inputs; an output with structural zeros is densified (wrapped
        once here), so every output comes back with all its entries, column-major.

    Notes
    -----
    :meth:`__call__` copies the arguments into internal arrays and returns the
    outputs as new numpy arrays, shape (n_out_i,) each (a list, in output order).
    Not thread-safe (one buffer per instance).
    """

    def __init__(self, fn: ca.Function):
        if any(fn.nnz_out(i) != fn.numel_out(i) for i in range(fn.n_out())):
            args = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
            fn = ca.Function(fn.name() + "_dense", args, [ca.densify(o) for o in fn.call(args)],
                             fn.name_in(), fn.name_out())
        self.fn = fn
        self._buf, self._trigger = fn.buffer()
        self._args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buf.set_res(i, memoryview(r))
        for i in range(fn.n_in()):
            if fn.nnz_in(i) != fn.numel_in(i):
                raise ValueError(f"{fn.name()}: input {fn.name_in(i)} is sparse")

    def __call__(self, *args) -> list[np.ndarray]:
        for a, v in zip(self._args, args):
            a[:] = v
        self._trigger()
        return [r.copy() for r in self._res]

    def call_nocopy(self, *args) -> list[np.ndarray]:
        """As :meth:`__call__`, but returns the internal result arrays: valid only
        until the next call of this instance."""
        for a, v in zip(self._args, args):
            a[:] = v
        self._trigger()
        return self._res


class PerFunction:
    """A least-recently-used cache of values made from a CasADi Function (a compiled version, a
    derivative Function, an evaluator), keyed by the Function's identity and further parts.

    An entry holds its Function, so that the Function's ``id`` stays its own while the entry
    lives (a Function freed and another allocated at its address is never taken for it).

    Parameters
    ----------
    size : int
        Entries kept.
    """

    def __init__(self, size: int):
        self.size = size
        self._entries: OrderedDict[tuple, tuple[ca.Function, Any]] = OrderedDict()

    def get(self, fn: ca.Function, make: Callable[[], Any], *key: Hashable) -> Any:
        """The value of (``fn``, ``key``), made by ``make()`` on first use."""
        k = (id(fn), *key)
        hit = self._entries.get(k)
        if hit is not None and hit[0] is fn:
            self._entries.move_to_end(k)
            return hit[1]
        value = make()
        self._entries[k] = (fn, value)
        if len(self._entries) > self.size:
            self._entries.popitem(last=False)
        return value


__all__ = ["FastFunction", "PerFunction"]
