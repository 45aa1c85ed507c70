"""Checks of configuration values with errors that name the field, the value and the range."""

from __future__ import annotations

import math


class ConfigError(ValueError):
    """A configuration value outside what is allowed."""


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def check_finite(name: str, value) -> float:
    if not _is_number(value) or not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r} is not allowed: it must be a finite number")
    return float(value)


def check_positive(name: str, value) -> float:
    check_finite(name, value)
    if value <= 0:
        raise ConfigError(f"{name} = {value!r} is not allowed: it must be > 0")
    return float(value)


def check_nonnegative(name: str, value) -> float:
    check_finite(name, value)
    if value < 0:
        raise ConfigError(f"{name} = {value!r} is not allowed: it must be >= 0")
    return float(value)


def check_range(name: str, value, low: float, high: float, *, inclusive: bool = True) -> float:
    check_finite(name, value)
    ok = low <= value <= high if inclusive else low < value < high
    if not ok:
        brackets = "[{}, {}]" if inclusive else "({}, {})"
        raise ConfigError(
            f"{name} = {value!r} is not allowed: it must lie in " + brackets.format(low, high)
        )
    return float(value)
