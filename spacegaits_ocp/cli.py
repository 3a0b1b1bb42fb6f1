"""The ``spacegaits`` command line.

Exit codes: 0 done and every check passed; 1 the solver or a check failed
(results are still written, ``"success": false``); 2 bad input (nothing is
written; the message names the file, the key, the value and what is allowed).
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import os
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
    "animate",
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


def build_parser(commands: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser with the sub-commands ``commands`` (default every one of
    :data:`COMMAND_MODULES`); each sub-command's module is imported when it is registered."""
    parser = _Parser(prog="spacegaits", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES if commands is None else commands:
        importlib.import_module(f"spacegaits_ocp.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # a named sub-command needs only its own module (and what it imports); anything else
    # (--help, no command, an unknown one) gets the whole parser and its message
    parser = build_parser([argv[0]] if argv and argv[0] in COMMAND_MODULES else None)
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except InputError as err:
        sys.stderr.write(f"spacegaits {args.command}: error: {err.message()}\n")
        return InputError.exit_code
    except BrokenPipeError:
        # the reader of stdout (e.g. `| head`) has gone: stop quietly, and let the interpreter's
        # final flush write to /dev/null instead of raising again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def run() -> None:
    """The ``spacegaits`` command (and ``python -m spacegaits_ocp``): :func:`main`, then the end of
    the process without the interpreter's module-by-module teardown.  Freeing the CasADi graphs,
    solvers and loaded kernels one object at a time costs a noticeable share of a short solve;
    the exit handlers (process pools, temporary directories) run and the output streams are
    flushed first, so nothing a command wrote is lost.  An exception still ends the process as
    Python does (a traceback, exit code 1)."""
    try:
        code = main()
    except SystemExit as stop:  # argparse's --help and usage errors
        code = stop.code
    if not isinstance(code, int):
        if code is not None:
            sys.stderr.write(f"{code}\n")
        code = 0 if code is None else 1
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (BrokenPipeError, ValueError):
            pass
    os._exit(code)


if __name__ == "__main__":
    run()
