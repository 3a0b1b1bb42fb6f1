"""What every result directory shares: JSON-safe values, the first keys of summary.json and
the schema version of the files a solve writes.

Schema versions (``schema_version`` in summary.json and solution.json):

1. (no key) before the biped took the quadruped's ``[design]`` / ``[environment]`` tables;
   result folders of that version are still read by ``simulate``, ``classify`` and the studies
   (their summary.json keys ``design.k``, ``gait``, ``model_parameters`` are unchanged).
2. the biped's design and environment as the quadruped's; summary.json and solution.json
   carry ``schema_version``; every result directory has a ``solution.json`` (the biped's,
   format ``spacegaits-biped-solution/1``, came with ``spacegaits solve --guess``: biped
   folders written before it lack the file, and ``--guess`` says so).

:func:`read_solution_json` reads a result directory's ``solution.json`` for
:func:`spacegaits_ocp.records.read_solution`, with the message of an
:class:`~spacegaits_ocp.errors.InputError` for every way it can be missing or unreadable.
"""

from __future__ import annotations

import json
from pathlib import Path

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.json_values import json_safe

#: Version of the summary.json / solution.json layout written now.
SCHEMA_VERSION = 2

#: What a writer's ``plots`` may be: ``"default"`` the figures a result directory keeps (two per
#: model family, the writer's ``DEFAULT_PLOTS``), ``"all"`` every figure of the family,
#: ``"none"`` none (``True`` and ``False`` mean ``"default"`` and ``"none"``).
PLOTS = ("default", "all", "none")


def plot_names(plots, default: tuple[str, ...], every: tuple[str, ...]) -> tuple[str, ...]:
    """The figure files a writer writes for its ``plots`` argument (:data:`PLOTS`).

    Parameters
    ----------
    plots : bool or str
        ``"default"`` / True, ``"all"`` or ``"none"`` / False.
    default, every : tuple of str
        The family's kept figures and all of its figures (file names).
    """
    choice = {True: "default", False: "none"}.get(plots, plots) if isinstance(plots, bool) else plots
    if choice not in PLOTS:
        raise ValueError(f"plots = {plots!r}: one of {', '.join(PLOTS)} (or True / False)")
    return {"default": default, "all": every, "none": ()}[choice]


def summary_head(problem, success: bool, reason: str) -> dict:
    """The first keys of every summary.json (biped and quadruped): ``schema_version``, ``problem``,
    ``problem_file``, ``model``, ``cost``, ``success``, ``reason``."""
    return {
        "schema_version": SCHEMA_VERSION,
        "problem": problem.name,
        "problem_file": str(problem.path) if problem.path else None,
        "model": problem.model,
        "cost": problem.cost,
        "success": success,
        "reason": reason,
    }


def write_json(path: Path, data: dict, indent: int | None = 2) -> None:
    """``data`` (made JSON-safe) as a JSON file with a final newline."""
    Path(path).write_text(json.dumps(json_safe(data), indent=indent) + "\n")


def read_summary(result_dir) -> dict:
    """summary.json of a result directory (any schema version)."""
    return json.loads((Path(result_dir) / "summary.json").read_text(encoding="utf-8"))


def read_solution_json(result_dir, source: str, key: str, allowed: str) -> dict:
    """The parsed ``solution.json`` of a result directory (any format: the caller checks it).

    Parameters
    ----------
    result_dir : str or pathlib.Path
        A directory written by ``spacegaits solve``.
    source, key : str
        Named in the :class:`~spacegaits_ocp.errors.InputError` (e.g. ``"command line"``,
        ``"--guess"``); its value is the directory.
    allowed : str
        What the caller accepts (the start of the error's "allowed" text).

    Raises
    ------
    InputError
        When the directory does not exist, has no ``solution.json`` (the message tells a folder
        written before schema_version 2 from one that is not a result directory at all), or the
        file is not a JSON object.
    """
    path = Path(result_dir)
    if not path.is_dir():
        raise InputError(source, key, str(result_dir), f"{allowed}; {path} is not a directory")
    file = path / "solution.json"
    if not file.is_file():
        summary = path / "summary.json"
        if not summary.is_file():
            why = f"{path} has neither solution.json nor summary.json: not a result directory of spacegaits solve"
        else:
            try:
                version = json.loads(summary.read_text(encoding="utf-8")).get("schema_version", 1)
            except (json.JSONDecodeError, UnicodeDecodeError, AttributeError):
                version = "unreadable"
            when = (f"before schema_version {SCHEMA_VERSION}" if isinstance(version, int) and version < SCHEMA_VERSION
                    else "before biped result directories had one")
            why = (f"{path} has no solution.json: it was written {when} (its summary.json has schema_version "
                   f"{version}); solve its problem again to write one")
        raise InputError(source, key, str(result_dir), f"{allowed}; {why}")
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(source, key, str(result_dir), f"{allowed}; {file} is not valid JSON: {err}") from None
    if not isinstance(data, dict):
        raise InputError(source, key, str(result_dir), f"{allowed}; {file} is not a JSON object")
    return data


def solve_extras(result) -> dict:
    """What every back end's summary.json adds after its own keys: ``active_constraints`` (the
    problem-file values whose bounds hold the optimum, with d cost / d value from the
    multipliers, and the active constraint groups by NLP name), ``search`` (the design search's
    profile and certificate, when one ran) and ``notes``."""
    out = {}
    res, ocp = result.nlp_result, result.ocp
    if res is not None and ocp is not None:
        out["active_constraints"] = {
            "by_key": [e for e in ocp.nlp.sensitivities(res) if e["active_rows"]],
            "groups": ocp.nlp.active_groups(res),
            "meaning": "d_cost_d_value: first-order change of the minimised cost per unit of the problem-file "
                       "value (from IPOPT's multipliers, summed over the mesh); a row is active where its "
                       "multiplier exceeds 1e-6 of the largest",
        }
    if result.search is not None:
        out["search"] = result.search
    if result.notes:
        out["notes"] = list(result.notes)
    return out


def write_search_plot(result, out_dir: Path) -> list[str]:
    """``profile.png`` of a design search (none without one); returns the file names written."""
    if result.search is None:
        return []
    # matplotlib is imported only when plots are written
    from spacegaits_ocp.plots.search import plot_profile

    reported = {"k": result.solution.design["k"], "objective": result.search["final_objective"]}
    return [plot_profile(result.search, reported, result.problem.cost, Path(out_dir) / "profile.png").name]
