"""The ``spacegaits`` command line.

Exit codes: 0 done and every check passed; 1 the solver or a check failed
(results are still written, ``"success": false``); 2 bad input (nothing is
written; the message names the file, the key, the value and what is allowed).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from spacegaits_ocp.errors import InputError

#: Sub-command modules under ``spacegaits_ocp.commands``, in ``--help`` order.
COMMAND_MODULES = [
    "solve",
    "compare",
    "sweep",
    "study",
    "table4",
    "transcriptions",
    "classify",
    "contact",
    "simulate",
    "terrain",
    "bodies",
    "list",
    "init",
]


class _Parser(argparse.ArgumentParser):
    """argparse with exit code 2 and a one-line message on bad options."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        sys.stderr.write(f"{self.prog}: command line: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="spacegaits", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(f"spacegaits_ocp.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except InputError as err:
        sys.stderr.write(f"spacegaits {args.command}: error: {err.message()}\n")
        return InputError.exit_code


if __name__ == "__main__":
    sys.exit(main())
