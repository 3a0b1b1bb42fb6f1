"""Command-line option types shared by the sub-commands."""

from __future__ import annotations

import argparse


def int_at_least(option: str, minimum: int, what: str = "an integer"):
    """argparse ``type`` for an integer >= ``minimum``; the error names the option, the value
    and what is allowed (argparse then exits with code 2)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{option} = {text!r} is not allowed: {what} >= {minimum}")
        return value

    return parse


def float_above(option: str, minimum: float, what: str = "a number"):
    """argparse ``type`` for a finite number > ``minimum``; the error names the option, the value
    and what is allowed (argparse then exits with code 2)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not (value > minimum and value < float("inf")):
            raise argparse.ArgumentTypeError(f"{option} = {text!r} is not allowed: {what} > {minimum:g}")
        return value

    return parse
