"""Errors that the command line turns into exit codes.

``InputError`` (exit code 2) is bad input: it names the file, the key, the value
and what is allowed, and nothing is written.  A failed solve or a failed
physical check is not an exception: it is reported in ``summary.json`` with
``"success": false`` and exit code 1.
"""

from __future__ import annotations


class InputError(Exception):
    """Bad user input (a problem file, a CSV, a command-line option).

    Parameters
    ----------
    source : str
        The file (or ``"command line"``) the bad input came from.
    key : str
        The key, column or option at fault (dotted for nested TOML tables).
    value : object
        The value that was given (``None`` where a key is missing).
    allowed : str
        What would have been accepted.
    """

    exit_code = 2

    def __init__(self, source: str, key: str, value: object, allowed: str):
        self.source = str(source)
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(self.message())

    def message(self) -> str:
        return f"{self.source}: {self.key} = {self.value!r} is not allowed: {self.allowed}"
