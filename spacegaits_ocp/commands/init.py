"""``spacegaits init NAME``: a shipped problem file copied here as ``NAME.toml``, to edit.

The copy is ``--from`` (default: NAME itself when it is a shipped problem, else
``biped_J1_kfree``) with its ``name`` key set to NAME; the comments are kept.  An existing
``NAME.toml`` is not overwritten without ``--force``.  Exit code 0 when the file was
written, 2 for bad input (nothing is written).
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.shipped import PROBLEMS, problem_path

SOURCE = "command line"
#: The problem copied when NAME is not itself a shipped problem.
DEFAULT_FROM = "biped_J1_kfree"
#: What NAME may be: a file name without a directory.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
#: A top-level ``name = "..."`` line (its value a basic or literal string), keeping a trailing comment.
_NAME_LINE = re.compile(r"""^(\s*name\s*=\s*)("[^"\\]*"|'[^']*')(.*)$""")
_TABLE_LINE = re.compile(r"^\s*\[")


def register(subparsers) -> None:
    parser = subparsers.add_parser("init", help="copy a shipped problem file here as NAME.toml, to edit",
                                   description=__doc__.splitlines()[0])
    parser.add_argument("name", metavar="NAME", help="the new problem's name; the file is NAME.toml in this directory")
    parser.add_argument("--from", dest="source", metavar="SHIPPED", default=None,
                        help=f"the shipped problem to copy (default: NAME if it is shipped, else {DEFAULT_FROM}; "
                             "see spacegaits list)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing NAME.toml")
    parser.set_defaults(run=run)


def with_name(text: str, name: str) -> str:
    """A problem file's text with its top-level ``name`` key set to ``name`` (``name`` must
    match :data:`NAME_PATTERN`, so it needs no escaping).  Text without a top-level ``name``
    key is returned unchanged: its name is then the file's stem, which is ``name``."""
    lines = text.splitlines(keepends=True)
    for i, line in enumerate(lines):
        if _TABLE_LINE.match(line):
            break
        match = _NAME_LINE.match(line.rstrip("\r\n"))
        if match:
            ending = line[len(line.rstrip("\r\n")):]
            lines[i] = f'{match.group(1)}"{name}"{match.group(3)}{ending}'
            break
    return "".join(lines)


def run(args) -> int:
    name = args.name.removesuffix(".toml")
    if not NAME_PATTERN.fullmatch(name):
        raise InputError(SOURCE, "NAME", args.name, "a file name without a directory (letters, digits, _ . -; "
                                                    "the file is NAME.toml in this directory)")
    shipped_name = args.source if args.source is not None else (
        name if PROBLEMS.name_of(name) is not None else DEFAULT_FROM)
    source = problem_path(shipped_name, SOURCE, "--from")
    out = Path(f"{name}.toml")
    if out.is_dir():
        raise InputError(SOURCE, "NAME", name, f"a name whose file is not a directory: {out} is a directory here")
    if out.exists() and not args.force:
        raise InputError(SOURCE, "NAME", name, f"a name whose file does not exist yet: {out} exists here "
                                               "(--force overwrites it)")
    text = with_name(source.read_text(encoding="utf-8"), name)
    prob = problem_file.from_dict(tomllib.loads(text), source=str(out), default_name=name)
    if prob.name != name:  # a name line with_name does not recognise: not written, rather than misnamed
        raise InputError(str(source), "name", prob.name, f'a top-level line name = "..." (to be set to {name!r})')
    out.write_text(text, encoding="utf-8")
    print(f"written {out} (from the shipped {source.stem}); edit it, then: spacegaits solve {out}")
    return 0
