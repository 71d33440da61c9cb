"""Argument parsers shared by the subcommands."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def number_arg(unit: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number in {unit}, got {text!r}") from None
        if value != value or value in (float("inf"), float("-inf")):
            raise argparse.ArgumentTypeError(f"expected a finite number in {unit}, got {text!r}")
        return value

    return parse


def pair(text: str | None, option: str, unit: str) -> tuple[float, float] | None:
    from ..errors import ParameterError

    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise ParameterError(f"{option} takes two numbers lo,hi in {unit}, got {text!r}") from None
    if not lo <= hi:
        raise ParameterError(f"{option}: lo must not exceed hi, got {lo:g} > {hi:g} {unit}")
    return lo, hi
