"""Value checks shared by the configuration dataclasses.

Each raises `ChannelConfigError` (a `ValueError`) whose message starts with
``name=value`` and says what is allowed; the scenario layer prefixes the dotted key.
"""

from __future__ import annotations

import math
import numbers

__all__ = [
    "ChannelConfigError",
    "check_bool",
    "check_choice",
    "check_finite",
    "check_int",
    "check_range",
]


class ChannelConfigError(ValueError):
    """A channel setting is invalid; the message names the key, the value and what is allowed."""


def check_range(
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Raise `ValueError` unless `low <= value <= high` (with the given open ends).

    NaN fails every comparison, so it is rejected too.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ChannelConfigError(f"{name}={show(value)} must be a real number")
    try:
        float(value)
    except OverflowError:
        raise ChannelConfigError(f"{name}={show(value)} is too large for a float") from None
    above_low = value > low if low_open else value >= low
    below_high = value < high if high_open else value <= high
    if not (above_low and below_high):
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        raise ChannelConfigError(
            f"{name}={show(value)} is outside the allowed range {left}{low}, {high}{right}"
        )


def check_choice(name: str, value: object, allowed: tuple[str, ...], what: str) -> None:
    if value not in allowed:
        raise ChannelConfigError(
            f"{name}={show(value)} is not a known {what}; allowed: {', '.join(allowed)}"
        )


#: Largest integer a key takes: every count fits in 64 bits.
INT64_MAX = 2**63 - 1


def show(value: object, limit: int = 80) -> str:
    """``repr(value)`` cut to `limit` characters with ``...``: errors never echo a huge value."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_int(name: str, value: object, low: int, high: int | None = INT64_MAX) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ChannelConfigError(f"{name}={show(value)} must be an integer")
    if value < low or (high is not None and value > high):
        top = "inf" if high is None else str(high)
        raise ChannelConfigError(
            f"{name}={show(value)} is outside the allowed range [{low}, {top}]"
        )


def check_bool(name: str, value: object) -> None:
    if not isinstance(value, bool):
        raise ChannelConfigError(f"{name}={show(value)} must be true or false")


def check_finite(name: str, value: float) -> None:
    check_range(name, value, -math.inf, math.inf, low_open=True, high_open=True)
