"""Regenerate the generated tables of the docs/*.md files from the code.

Run from the repository root::

    python docs/generate.py            # rewrite every generated block in place
    python docs/generate.py --check    # write nothing; exit 1 naming the stale blocks

A generated block in a markdown file is the text between the two marker lines::

    <!-- generated: NAME (python docs/generate.py; do not edit by hand) -->

    ...

    <!-- end generated: NAME -->

where NAME is a key of :data:`BLOCKS`.  Everything outside the markers is written by hand.
``tests/test_docs.py`` fails when a block differs from what this script would write.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from a checkout
    sys.path.insert(0, str(ROOT))

DOCS = ROOT / "docs"
BEGIN = "<!-- generated: {name} (python docs/generate.py; do not edit by hand) -->"
END = "<!-- end generated: {name} -->"
BLOCK = re.compile(r"<!-- generated: (?P<name>[a-z0-9_.]+) \(python docs/generate.py; do not edit by hand\) -->\n\n?"
                   r"(?P<body>.*?)\n*<!-- end generated: (?P=name) -->", re.DOTALL)


def _cell(text: str) -> str:
    """Text for a markdown table cell (pipes escaped, one line)."""
    return " ".join(str(text).split()).replace("|", "\\|")


def columns_table(columns) -> str:
    """A markdown table of (name, unit, meaning) columns."""
    lines = ["| column | unit | meaning |", "|---|---|---|"]
    lines += [f"| `{n}` | {u} | {_cell(m)} |" for n, u, m in columns]
    return "\n".join(lines)


def _quadruped_layout(model: str):
    from spacegaits_ocp.models.quadruped_coronal import CORONAL_LAYOUT
    from spacegaits_ocp.models.quadruped_sagittal import SAGITTAL_LAYOUT

    return CORONAL_LAYOUT if model == "quadruped_coronal" else SAGITTAL_LAYOUT


def quadruped_trajectory_columns(model: str) -> list[tuple[str, str, str]]:
    """The quadruped's trajectory.csv columns, from the back end's own list (no NLP is built:
    the list needs only the model: a 3D phase is built, not compiled)."""
    from spacegaits_ocp.solve.backends.quadruped import MODEL_BUILDERS, trajectory_columns

    return trajectory_columns(MODEL_BUILDERS[model]())


def quadruped_simulation_columns(model: str) -> list[tuple[str, str, str]]:
    """The columns of a quadruped run's simulation.csv."""
    from spacegaits_ocp.simulate.quadruped.files import simulation_columns

    return simulation_columns(_quadruped_layout(model))


def subparsers() -> dict[str, argparse.ArgumentParser]:
    """{command name: its parser} of ``spacegaits`` (``spacegaits_ocp.cli.build_parser``)."""
    from spacegaits_ocp.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    """A parser's arguments in ``--help`` order, without ``--help``."""
    return [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]


def invocation(action: argparse.Action) -> str:
    """How an argument is written: ``PROBLEM``, ``--out DIR``, ``--plots default|all|none``,
    ``--case-plots [default|all]``, ``--no-plots``."""
    if action.choices is not None and action.metavar is None:
        value = "|".join(str(c) for c in action.choices)
    else:
        value = action.metavar or (action.dest if not action.option_strings else action.dest.upper())
    if not action.option_strings:
        return value
    names = ", ".join(action.option_strings)
    if action.nargs == 0:
        return names
    return f"{names} [{value}]" if action.nargs == "?" else f"{names} {value}"


def options_table(parser: argparse.ArgumentParser) -> str:
    """A markdown table of a command's arguments and their help texts."""
    lines = ["| argument | meaning |", "|---|---|"]
    for a in options(parser):
        text = (a.help or "") % {**vars(a), "prog": parser.prog} if a.help and "%" in a.help else (a.help or "")
        lines.append(f"| `{_cell(invocation(a))}` | {_cell(text) or '-'} |")
    return "\n".join(lines)


def _problem_keys(model: str):
    from spacegaits_ocp import problem

    return lambda: problem.schema_markdown(model)


def _terrain_keys() -> str:
    from spacegaits_ocp.terrain.files import schema_markdown

    return schema_markdown()


def _biped_trajectory() -> str:
    from spacegaits_ocp.records.biped import TRAJECTORY_COLUMNS

    return columns_table(TRAJECTORY_COLUMNS)


def _command_options(name: str):
    return lambda: options_table(subparsers()[name])


def _command_names() -> list[str]:
    from spacegaits_ocp.cli import COMMAND_MODULES

    return list(COMMAND_MODULES)


#: Every generated block: name -> function returning its markdown.
BLOCKS = {
    "problem_keys.biped": _problem_keys("biped"),
    "problem_keys.quadruped_sagittal": _problem_keys("quadruped_sagittal"),
    "problem_keys.quadruped_coronal": _problem_keys("quadruped_coronal"),
    "problem_keys.quadruped_3d": _problem_keys("quadruped_3d"),
    "terrain_keys": _terrain_keys,
    "trajectory.biped": _biped_trajectory,
    "trajectory.quadruped_sagittal": lambda: columns_table(quadruped_trajectory_columns("quadruped_sagittal")),
    "trajectory.quadruped_coronal": lambda: columns_table(quadruped_trajectory_columns("quadruped_coronal")),
    "trajectory.quadruped_3d": lambda: columns_table(quadruped_trajectory_columns("quadruped_3d")),
    "simulation.quadruped_sagittal": lambda: columns_table(quadruped_simulation_columns("quadruped_sagittal")),
    **{f"options.{name}": _command_options(name) for name in _command_names()},
}


def blocks_in(text: str) -> list[tuple[str, str]]:
    """(name, body) of every generated block of a markdown text, in order."""
    return [(m["name"], m["body"]) for m in BLOCK.finditer(text)]


def regenerate(text: str, cache: dict | None = None) -> str:
    """``text`` with every generated block's body replaced by its current content."""
    cache = {} if cache is None else cache

    def body(m: re.Match) -> str:
        name = m["name"]
        if name not in BLOCKS:
            raise KeyError(f"unknown generated block {name!r} (known: {', '.join(BLOCKS)})")
        if name not in cache:
            cache[name] = BLOCKS[name]()
        return f"{BEGIN.format(name=name)}\n\n{cache[name]}\n\n{END.format(name=name)}"

    return BLOCK.sub(body, text)


def markdown_files() -> list[Path]:
    return sorted(DOCS.glob("*.md"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 when a block is stale")
    args = parser.parse_args(argv)
    cache: dict = {}
    stale = []
    for path in markdown_files():
        text = path.read_text(encoding="utf-8")
        new = regenerate(text, cache)
        if new != text:
            stale.append(path.relative_to(ROOT))
            if not args.check:
                path.write_text(new, encoding="utf-8")
    verb = "stale" if args.check else "rewritten"
    for p in stale:
        print(f"{verb}: {p}")
    if not stale:
        print("every generated block is current")
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
