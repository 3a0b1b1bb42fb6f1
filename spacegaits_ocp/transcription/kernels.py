"""Compiled interval kernels, cached on disk by a hash of the Function.

The collocation NLP evaluates one SX interval Function (and its derivatives) N times
per IPOPT iteration.  This module generates C code for that Function and for the
three derivative Functions CasADi's MX automatic differentiation asks of it, compiles
them once into a shared library and loads the library as an ``external`` Function,
so that every later build of the same interval (any mesh, any problem with the same
model structure) only loads it.

Notation
--------
F(z_1..z_m) -> (y_1..y_n)   the interval Function, inputs z_i, outputs y_j.
``jac_F``       dy/dz, every block (CasADi's ``F.jacobian()``): constraint Jacobian.
``adj1_F``      (z, y, ybar) -> zbar = (dy/dz)^T ybar (``F.reverse(1)``): gradients.
``jac_adj1_F``  the Jacobian of ``adj1_F``, which MX uses for the Hessian of the
                Lagrangian: d zbar / d z = sum_j ybar_j d^2 y_j / dz^2 (built here
                from one symmetric SX Hessian, which is about half the operations of
                differentiating ``adj1_F`` again), d zbar / d ybar = (dy/dz)^T, and
                d zbar / d y = 0.

The library is keyed by the SHA-1 of ``F.serialize()`` and the compiler flags; it is
compiled to a temporary name and renamed into place, under a file lock, so that
concurrent processes compile it once.  Without a C compiler the SX Function is used
as it is.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

#: Compiler and flags (-O1: measured here, -O2/-O3 compile several times longer for
#: little faster code on these straight-line functions).
COMPILER = "gcc"
FLAGS = ("-O1", "-shared", "-fPIC")
#: Flags of a Function with more than :data:`LARGE_INSTRUCTIONS` instructions (its derivative
#: blocks are an order of magnitude larger): gcc -O1 on the 3D quadruped's stance interval, whose
#: Hessian block has over a million instructions, exhausts this machine's memory, -O0 compiles it.
LARGE_FLAGS = ("-O0", "-shared", "-fPIC")
LARGE_INSTRUCTIONS = 20_000
#: Options of the loaded external Function: forward derivatives through ``jac_F``
#: (as the SX interval Function's options in collocation.py).
EXTERNAL_OPTIONS = {"enable_forward": False, "der_options": {"enable_forward": False}}
CACHE_ENV = "SPACEGAITS_CACHE"


@dataclass(frozen=True)
class KernelInfo:
    """What :func:`compiled_kernel` did.

    Attributes
    ----------
    path : pathlib.Path or None
        The shared library (None when no compiler was found).
    compiled : bool
        True when this call compiled it (False: loaded from the cache).
    seconds : float
        Code generation and compilation time of this call [s] (0 when cached).
    """

    path: Path | None
    compiled: bool
    seconds: float


def cache_dir() -> Path:
    """``$SPACEGAITS_CACHE`` or ``~/.cache/spacegaits_ocp``, plus ``kernels``."""
    root = os.environ.get(CACHE_ENV) or os.path.join(os.path.expanduser("~"), ".cache", "spacegaits_ocp")
    return Path(root) / "kernels"


def compiler_available() -> bool:
    return shutil.which(COMPILER) is not None


def hessian_jacobian_of_reverse(F: ca.Function) -> ca.Function:
    """``jac_adj1_<F>`` with the signature of ``F.reverse(1).jacobian()``, built from the
    symmetric Hessian of ybar^T F(z) (see the module's Notation)."""
    A = F.reverse(1)
    JA = A.jacobian()
    z = [ca.SX.sym(F.name_in(i), F.sparsity_in(i)) for i in range(F.n_in())]
    y_nom = [ca.SX.sym("out_" + F.name_out(j), F.sparsity_out(j)) for j in range(F.n_out())]
    ybar = [ca.SX.sym("adj_" + F.name_out(j), F.sparsity_out(j)) for j in range(F.n_out())]
    zbar_nom = [ca.SX.sym("out_adj_" + F.name_in(i), F.sparsity_in(i)) for i in range(F.n_in())]
    y = F.call(z, True, False)
    zv = ca.vertcat(*[ca.vec(v) for v in z])
    lag = sum((ca.dot(b, v) for b, v in zip(ybar, y) if v.numel()), ca.SX(0))
    H = ca.hessian(lag, zv)[0]
    Jy = [ca.jacobian(ca.vec(v), zv) for v in y]
    off = [0]
    for v in z:
        off.append(off[-1] + v.numel())
    outs = {}
    for i in range(F.n_in()):
        rows = slice(off[i], off[i + 1])
        name_i = F.name_in(i)
        for k in range(F.n_in()):
            outs[f"jac_adj_{name_i}_{F.name_in(k)}"] = H[rows, off[k]:off[k + 1]]
        for j in range(F.n_out()):
            outs[f"jac_adj_{name_i}_out_{F.name_out(j)}"] = ca.SX(F.sparsity_in(i).numel(), F.sparsity_out(j).numel())
            outs[f"jac_adj_{name_i}_adj_{F.name_out(j)}"] = Jy[j][:, rows].T
    names_out = [JA.name_out(k) for k in range(JA.n_out())]
    missing = set(names_out) - set(outs)
    if missing:
        raise RuntimeError(f"unexpected Jacobian outputs of {A.name()}: {sorted(missing)[:4]}")
    names_in = [JA.name_in(k) for k in range(JA.n_in())]
    syms = dict(zip([F.name_in(i) for i in range(F.n_in())]
                    + ["out_" + F.name_out(j) for j in range(F.n_out())]
                    + ["adj_" + F.name_out(j) for j in range(F.n_out())]
                    + ["out_adj_" + F.name_in(i) for i in range(F.n_in())], z + y_nom + ybar + zbar_nom))
    return ca.Function(JA.name(), [syms[n] for n in names_in], [outs[n] for n in names_out],
                       names_in, names_out, {"cse": True})


def constraint_jacobian_kernel(F: ca.Function, library=None) -> ca.Function:
    """``jacobian_<F>(z_1..z_m) -> J`` (ny, nz): d [vec(y_1); ..; vec(y_n)] / d [vec(z_1); ..; vec(z_m)],
    from the compiled ``jac_<F>`` of ``library`` (a path), from a :class:`Composition`'s parts, or,
    without either, from F's SX."""
    if isinstance(library, Composition):
        return library.jacobian_kernel(F)
    JF = ca.external(f"jac_{F.name()}", str(library)) if library is not None else F.jacobian()
    names_in = [F.name_in(i) for i in range(F.n_in())]
    names_out = [F.name_out(j) for j in range(F.n_out())]
    z = _inputs(F)
    res = JF.call(dict(zip(names_in, z)))
    J = ca.blockcat([[res[f"jac_{o}_{a}"] for a in names_in] for o in names_out])
    return ca.Function(f"jacobian_{F.name()}", z, [J], names_in, ["jac"])


def lagrangian_hessian_kernel(F: ca.Function, library=None, gradient: bool = False,
                              upper: bool = True) -> ca.Function:
    """``hess_<F>(z_1..z_m, ybar_1..ybar_n) -> H [, zbar]``: the upper triangle of
    H = d^2 (sum_j ybar_j^T y_j) / dz^2 for the stacked inputs z = [vec(z_1); ..; vec(z_m)]
    and, with ``gradient``, zbar = d (sum_j ybar_j^T y_j) / dz (nz,).

    From the compiled ``jac_adj1_<F>`` of ``library`` (built by :func:`build_library`), or,
    without a library, from the SX Function F (:func:`hessian_jacobian_of_reverse`); for a
    :class:`Composition`, from its parts' (``upper`` False: the whole symmetric H).
    """
    if isinstance(library, Composition):
        return library.hessian_kernel(F, gradient)
    JA = (ca.external(f"jac_adj1_{F.name()}", str(library)) if library is not None
          else hessian_jacobian_of_reverse(F))
    names_in = [F.name_in(i) for i in range(F.n_in())]
    names_out = [F.name_out(j) for j in range(F.n_out())]
    z = _inputs(F)
    ybar = [ca.MX.sym("adj_" + name, F.sparsity_out(j)) for j, name in enumerate(names_out)]
    args = {name: v for name, v in zip(names_in, z)}
    args.update({"adj_" + name: v for name, v in zip(names_out, ybar)})
    res = JA.call(args)
    H = ca.blockcat([[res[f"jac_adj_{a}_{b}"] for b in names_in] for a in names_in])
    outs, out_names = [ca.triu(H) if upper else H], ["hess"]
    if gradient:
        # d zbar_i / d ybar_j = (d y_j / d z_i)^T
        outs.append(ca.vertcat(*[sum((ca.mtimes(res[f"jac_adj_{a}_adj_{b}"], ca.vec(y))
                                      for b, y in zip(names_out, ybar) if y.numel()),
                                     ca.MX(F.sparsity_in(i).numel(), 1))
                                 for i, a in enumerate(names_in)]))
        out_names.append("grad")
    return ca.Function(f"hess_{F.name()}" + ("_grad" if gradient else ""), z + ybar, outs,
                       names_in + ["adj_" + name for name in names_out], out_names)


@dataclass(frozen=True, eq=False)
class Part:
    """One call of a point Function inside a :class:`Composition`.

    Attributes
    ----------
    function : casadi.Function
        The point Function f (SX, or the ``external`` of a compiled library).
    library : pathlib.Path or None
        Its compiled library (None: its derivatives from its SX).
    inputs : casadi.DM
        (n_f, nz) T: f's stacked inputs are T z + c.
    outputs : casadi.DM
        (ny, m_f) P: f's stacked outputs enter y as P f(T z + c).
    offset : casadi.DM
        (n_f,) c.
    """

    function: ca.Function
    library: Path | None
    inputs: ca.DM
    outputs: ca.DM
    offset: ca.DM

    def arguments(self, zv: ca.MX) -> list[ca.MX]:
        """f's inputs at the stacked inputs ``zv`` of the composition."""
        return _split(self.function, ca.mtimes(self.inputs, zv) + self.offset)


@dataclass(frozen=True, eq=False)
class Composition:
    """A kernel made of calls of smaller Functions on affine maps of its inputs:
    ``y = sum_c P_c f_c(T_c z + c_c) + L z`` (z, y: the stacked inputs and outputs, see the module's
    Notation).  Its derivatives are those of the parts, composed here:
    ``dy/dz = sum_c P_c J_c T_c + L`` and ``H = sum_c T_c^T H_c(P_c^T ybar) T_c`` (J_c, H_c at
    T_c z + c_c), so that only one
    part's derivative code is generated and compiled however often it is called.

    Compared and hashed by identity (a cache key of the kernel it belongs to).

    Attributes
    ----------
    parts : tuple of Part
    linear : casadi.DM
        (ny, nz) L.
    """

    parts: tuple[Part, ...]
    linear: ca.DM

    def function(self, name: str, names_in: list[str], sizes_in: list[int], names_out: list[str],
                 sizes_out: list[int]) -> ca.Function:
        """The composed Function as MX, with dense column inputs and outputs of these names and sizes."""
        z = [ca.MX.sym(n, k) for n, k in zip(names_in, sizes_in)]
        y = self._outputs(ca.vertcat(*z))
        offsets = list(np.cumsum([0, *sizes_out]))
        return ca.Function(name, z, [ca.densify(y[offsets[j]:offsets[j + 1]]) for j in range(len(sizes_out))],
                           names_in, names_out)

    def _outputs(self, zv: ca.MX) -> ca.MX:
        y = ca.mtimes(self.linear, zv)
        for part in self.parts:
            y += ca.mtimes(part.outputs, ca.vertcat(*part.function.call(part.arguments(zv))))
        return y

    def _per_function(self, make) -> dict[int, ca.Function]:
        """``make(part)`` once for each distinct point Function of the parts (they share one), by id."""
        return {id(part.function): make(part) for part in {id(p.function): p for p in self.parts}.values()}

    def jacobian_kernel(self, F: ca.Function) -> ca.Function:
        """As :func:`constraint_jacobian_kernel` of F."""
        z = _inputs(F)
        zv = ca.vertcat(*z)
        J = ca.MX(self.linear)
        kernels = self._per_function(lambda part: constraint_jacobian_kernel(part.function, part.library))
        for part in self.parts:
            J += ca.mtimes([part.outputs, kernels[id(part.function)](*part.arguments(zv)), part.inputs])
        return ca.Function(f"jacobian_{F.name()}", z, [J], [F.name_in(i) for i in range(F.n_in())], ["jac"])

    def hessian_kernel(self, F: ca.Function, gradient: bool) -> ca.Function:
        """As :func:`lagrangian_hessian_kernel` of F."""
        z = _inputs(F)
        names_out = [F.name_out(j) for j in range(F.n_out())]
        ybar = [ca.MX.sym("adj_" + name, F.sparsity_out(j)) for j, name in enumerate(names_out)]
        zv, yv = ca.vertcat(*z), ca.vertcat(*[ca.vec(b) for b in ybar])
        H = ca.MX(zv.numel(), zv.numel())
        grad = ca.mtimes(self.linear.T, yv)
        kernels = self._per_function(lambda part: lagrangian_hessian_kernel(part.function, part.library,
                                                                          gradient=gradient, upper=False))
        for part in self.parts:
            f = part.function
            out = kernels[id(f)](*part.arguments(zv), *_split(f, ca.mtimes(part.outputs.T, yv), outputs=True))
            H += ca.mtimes([part.inputs.T, out[0] if gradient else out, part.inputs])
            if gradient:
                grad += ca.mtimes(part.inputs.T, out[1])
        outs, out_names = [ca.triu(H)], ["hess"]
        if gradient:
            outs.append(grad)
            out_names.append("grad")
        return ca.Function(f"hess_{F.name()}" + ("_grad" if gradient else ""), z + ybar, outs,
                           [F.name_in(i) for i in range(F.n_in())] + ["adj_" + n for n in names_out], out_names)


def _inputs(F: ca.Function) -> list[ca.MX]:
    return [ca.MX.sym(F.name_in(i), F.sparsity_in(i)) for i in range(F.n_in())]


def _split(f: ca.Function, v: ca.MX, outputs: bool = False) -> list[ca.MX]:
    """The stacked vector ``v`` cut into f's inputs (or outputs), each reshaped to its shape."""
    n = f.n_out() if outputs else f.n_in()
    shapes = [f.size_out(j) if outputs else f.size_in(j) for j in range(n)]
    offsets = list(np.cumsum([0, *[a * b for a, b in shapes]]))
    return [ca.reshape(v[offsets[j]:offsets[j + 1]], *shapes[j]) for j in range(n)]


def _library_key(F: ca.Function, flags: tuple = FLAGS, derivatives: bool = True) -> str:
    h = hashlib.sha1()
    h.update(F.serialize().encode())
    h.update(" ".join((COMPILER, *flags, ca.__version__)).encode())
    if not derivatives:
        h.update(b"no derivatives")
    return h.hexdigest()[:20]


def build_library(F: ca.Function, path: Path, flags: tuple = FLAGS, derivatives: bool = True) -> None:
    """Generate and compile the kernel library of F at ``path`` (compiler ``flags``; with
    ``derivatives`` False, F alone)."""
    name = F.name()
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        src = f"{name}_kernel.c"
        cg = ca.CodeGenerator(src, {"with_header": False})
        cg.add(F)
        if derivatives:
            cg.add(F.jacobian())
            cg.add(F.reverse(1))
            cg.add(hessian_jacobian_of_reverse(F))
        cg.generate(tmp + os.sep)
        out = Path(tmp) / "kernel.so"
        subprocess.run([COMPILER, *flags, str(Path(tmp) / src), "-o", str(out), "-lm"], check=True,
                       capture_output=True)
        os.replace(out, path)


#: The sources whose code shapes a compiled kernel: a change to one of them retires every
#: :func:`cached_library` entry (the libraries then compile again).
_SOURCES = ("collocation.py", "kernels.py")


@functools.cache
def _sources_digest() -> str:
    h = hashlib.sha1()
    for name in _SOURCES:
        h.update((Path(__file__).parent / name).read_bytes())
    return h.hexdigest()


def _index_path(content_key: str) -> Path:
    h = hashlib.sha1(f"{content_key}|{COMPILER}|{ca.__version__}|{_sources_digest()}".encode())
    return cache_dir() / "index" / h.hexdigest()[:20]


def cached_library(content_key: str) -> tuple[ca.Function, Path] | None:
    """The compiled kernel recorded under ``content_key`` by :func:`record_library` (a digest of
    everything the kernel is built from) and its library, loaded without building its SX
    Function; None when there is none (or no compiler, or an unreadable entry)."""
    if not compiler_available():
        return None
    try:
        name, library = _index_path(content_key).read_text().split("\t")
        if not Path(library).is_file():
            return None
        return ca.external(name, library, EXTERNAL_OPTIONS), Path(library)
    except (OSError, ValueError, RuntimeError):
        return None


def record_library(content_key: str, name: str, library: Path) -> None:
    """Record that the kernel of ``content_key`` is Function ``name`` of ``library``."""
    path = _index_path(content_key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(f"{name}\t{library}")
        os.replace(tmp, path)
    except OSError:
        pass  # no index: the next build hashes the Function again


def default_flags(F: ca.Function) -> tuple[str, ...]:
    """:data:`LARGE_FLAGS` for an SX Function of more than :data:`LARGE_INSTRUCTIONS` instructions,
    else :data:`FLAGS`."""
    return LARGE_FLAGS if F.is_a("SXFunction") and F.n_instructions() > LARGE_INSTRUCTIONS else FLAGS


def compiled_kernel(F: ca.Function, flags: tuple | None = None, derivatives: bool = True,
                    finite_differences: bool = False) -> tuple[ca.Function, KernelInfo]:
    """The compiled ``external`` version of F (building the library on first use), or F itself
    when no C compiler is available.  ``flags``: compiler flags (default :data:`FLAGS`, or
    :data:`LARGE_FLAGS` for an SX Function of more than :data:`LARGE_INSTRUCTIONS` instructions;
    part of the cache key), e.g. ``-O0`` for a Function evaluated rarely whose -O1 compile is long.
    ``derivatives`` False compiles F alone (for numeric evaluation, e.g. a simulator's right-hand
    side; derivatives of the external then fail, unless ``finite_differences``: then the external
    answers a derivative request by finite differences, e.g. the Jacobian Function CVODES builds
    when it is created, which its functional iteration never evaluates)."""
    flags = default_flags(F) if flags is None else tuple(flags)
    if not compiler_available():
        return F, KernelInfo(None, False, 0.0)
    directory = cache_dir()
    path = directory / f"{F.name()}_{_library_key(F, flags, derivatives)}.so"
    t0 = time.perf_counter()
    built = False
    try:
        directory.mkdir(parents=True, exist_ok=True)
        if not path.is_file():
            with open(directory / (path.name + ".lock"), "w") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)
                try:
                    if not path.is_file():
                        build_library(F, path, flags, derivatives)
                        built = True
                finally:
                    fcntl.flock(lock, fcntl.LOCK_UN)
        ext = ca.external(F.name(), str(path), {"enable_fd": True} if finite_differences else EXTERNAL_OPTIONS)
    except (OSError, subprocess.CalledProcessError, RuntimeError) as err:
        # An unwritable cache, a failed compile or an unloadable library: the SX Function
        # computes the same values, only slower.
        warnings.warn(f"compiled kernel of {F.name()} unavailable ({type(err).__name__}: {err}); "
                      "using the SX Function", RuntimeWarning, stacklevel=2)
        return F, KernelInfo(None, False, 0.0)
    return ext, KernelInfo(path, built, time.perf_counter() - t0 if built else 0.0)
