"""The problem and terrain files shipped with the package, and how a command-line argument
names one.

The files are package data, ``spacegaits_ocp/data/problems/*.toml`` and
``spacegaits_ocp/data/terrains/*.toml``, so they are in an installed wheel as in an editable
install; in a checkout, ``problems/`` and ``terrains/`` at the repository root are symlinks to
those directories.

An argument resolves as follows (:func:`resolve_problem`, :func:`resolve_terrain`): a file that
exists is used as it is given; otherwise a shipped name is looked up, written as ``NAME``,
``NAME.toml`` or ``problems/NAME.toml`` (``terrains/NAME.toml`` for a terrain), so the
repository's own paths work from any directory.  Anything else is an
:class:`~spacegaits_ocp.errors.InputError` that lists the shipped names.

A leaf module: it imports only :mod:`spacegaits_ocp.errors`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from spacegaits_ocp.errors import InputError

#: The package's data directory.
DATA_DIR = Path(__file__).resolve().parent / "data"
#: The shipped problem files (``NAME.toml``).
PROBLEM_DIR = DATA_DIR / "problems"
#: The shipped terrain files (``NAME.toml``).
TERRAIN_DIR = DATA_DIR / "terrains"
#: Suffix of every shipped file.
SUFFIX = ".toml"


@dataclass(frozen=True)
class Kind:
    """One kind of shipped file.

    Parameters
    ----------
    label : str
        What a file of this kind is, in messages ("problem", "terrain").
    directory : Path
        The package-data directory that holds the shipped files.
    checkout_dir : str
        The directory's name at the repository root, accepted in front of a shipped name
        (``problems/NAME.toml``).
    list_command : str
        The command that lists the shipped files, named in messages.
    """

    label: str
    directory: Path
    checkout_dir: str
    list_command: str

    def files(self) -> list[Path]:
        """The shipped files, sorted by name (empty when the package data is missing)."""
        return sorted(self.directory.glob(f"*{SUFFIX}"))

    def names(self) -> list[str]:
        """The shipped names (file names without ``.toml``), sorted."""
        return [p.stem for p in self.files()]

    def name_of(self, arg: str | Path) -> str | None:
        """The shipped name that ``arg`` is written as (``NAME``, ``NAME.toml``,
        ``<checkout_dir>/NAME.toml``), or None when it has another form or names no shipped file."""
        path = Path(arg)
        if path.parent not in (Path("."), Path(self.checkout_dir)):
            return None
        name = path.name.removesuffix(SUFFIX)
        return name if name and (self.directory / f"{name}{SUFFIX}").is_file() else None

    def allowed(self, what: str) -> str:
        """The ``allowed`` text of an InputError: ``what``, then the shipped names."""
        names = self.names()
        shipped = ", ".join(names) if names else "none (the package data is missing: reinstall spacegaits_ocp)"
        return f"{what} ({self.label}s shipped: {shipped}; see `{self.list_command}`)"

    def shipped(self, arg: str | Path, source: str = "command line", key: str = "NAME") -> Path:
        """The shipped file that ``arg`` names, whether or not a file of that name exists here.

        Raises
        ------
        InputError
            ``arg`` names no shipped file; the message lists the shipped names.
        """
        name = self.name_of(arg)
        if name is None:
            raise InputError(source, key, str(arg), self.allowed(f"the name of a shipped {self.label}"))
        return self.directory / f"{name}{SUFFIX}"

    def resolve(self, arg: str | Path, source: str = "command line", key: str = "FILE") -> Path:
        """The file a user's argument names: ``arg`` itself when it is an existing file (as
        given, relative paths stay relative), else the shipped file it names.

        Raises
        ------
        InputError
            ``arg`` is neither an existing file nor a shipped name; the message lists the
            shipped names.
        """
        path = Path(arg)
        if path.is_file():
            return path
        name = self.name_of(arg)
        if name is None:
            raise InputError(source, key, str(arg),
                             self.allowed(f"an existing TOML {self.label} file or the name of a shipped {self.label}"))
        return self.directory / f"{name}{SUFFIX}"


#: The shipped problem files.
PROBLEMS = Kind("problem", PROBLEM_DIR, "problems", "spacegaits list")
#: The shipped terrain files.
TERRAINS = Kind("terrain", TERRAIN_DIR, "terrains", "spacegaits list --terrains")


def problem_files() -> list[Path]:
    """The shipped problem files, sorted by name."""
    return PROBLEMS.files()


def problem_names() -> list[str]:
    """The shipped problem names (``biped_J1_kfree``, ...), sorted."""
    return PROBLEMS.names()


def terrain_files() -> list[Path]:
    """The shipped terrain files, sorted by name."""
    return TERRAINS.files()


def terrain_names() -> list[str]:
    """The shipped terrain names (``rock_spikes``, ...), sorted."""
    return TERRAINS.names()


def problem_path(name: str, source: str = "command line", key: str = "NAME") -> Path:
    """The shipped problem file ``name`` (``NAME``, ``NAME.toml`` or ``problems/NAME.toml``),
    even where a file of that name exists in the working directory; InputError otherwise."""
    return PROBLEMS.shipped(name, source, key)


def terrain_path(name: str, source: str = "command line", key: str = "NAME") -> Path:
    """The shipped terrain file ``name`` (``NAME``, ``NAME.toml`` or ``terrains/NAME.toml``);
    InputError otherwise."""
    return TERRAINS.shipped(name, source, key)


def resolve_problem(arg: str | Path, source: str = "command line", key: str = "PROBLEM") -> Path:
    """A problem argument as a file: an existing file as given, else the shipped problem it
    names; InputError (listing the shipped problems) otherwise."""
    return PROBLEMS.resolve(arg, source, key)


def resolve_terrain(arg: str | Path, source: str = "command line", key: str = "--terrain") -> Path:
    """A terrain argument as a file: an existing file as given, else the shipped terrain it
    names; InputError (listing the shipped terrains) otherwise."""
    return TERRAINS.resolve(arg, source, key)
