"""Argument types shared by the ``flexhdp`` sub-commands (argparse ``type=`` callables)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

__all__ = ["float_between", "int_at_least", "jobs"]


def int_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type for an int >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an int >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an int >= {minimum}, got {value}")
        return value

    return parse


def float_between(low: float, high: float) -> Callable[[str], float]:
    """An argparse type for a float in the open interval (``low``, ``high``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be a number in ({low:g}, {high:g}), got {text!r}"
            ) from None
        if not low < value < high:
            raise argparse.ArgumentTypeError(f"must be in ({low:g}, {high:g}), got {value:g}")
        return value

    return parse


def jobs(text: str) -> int:
    """An argparse type for a worker count: a non-zero int, -1 meaning all cores."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-zero int, got {text!r}") from None
    if value == 0:
        raise argparse.ArgumentTypeError("must be a non-zero int (-1: all cores), got 0")
    return value
