"""Errors that speak physics.

Every input check in Spanwise raises one of these, with a message that names the parameter,
the value, the unit and what is allowed. The CLI turns them into one line and exit status 2.
"""

from __future__ import annotations

__all__ = ["ConfigError", "ProfileCoverageError", "SpanwiseError", "check_positive", "check_range"]


class SpanwiseError(Exception):
    """Base of every error Spanwise raises on purpose."""


class ConfigError(SpanwiseError, ValueError):
    """A parameter, option or configuration value is outside what is allowed."""


class ProfileCoverageError(ConfigError):
    """A road profile does not cover every axle from the start to the end of a crossing."""


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return repr(value) if isinstance(value, str) else str(value)


def check_positive(name: str, value: float, unit: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float if it is finite and > 0 (>= 0 with ``allow_zero``).

    Raises
    ------
    ConfigError
        Naming the parameter, the value, its unit and what is allowed.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} = {value!r} is not a number (unit: {unit})") from None
    ok = v >= 0.0 if allow_zero else v > 0.0
    if not ok or v != v or v in (float("inf"), float("-inf")):
        allowed = "a finite number >= 0" if allow_zero else "a finite number > 0"
        u = f" {unit}" if unit else ""
        raise ConfigError(f"{name} = {_fmt(value)}{u}: must be {allowed}")
    return v


def check_range(name: str, value: float, unit: str, low: float, high: float) -> float:
    """Return ``value`` as float if ``low <= value <= high``, else raise :class:`ConfigError`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} = {value!r} is not a number (unit: {unit})") from None
    if not (low <= v <= high):
        u = f" {unit}" if unit else ""
        raise ConfigError(
            f"{name} = {_fmt(value)}{u}: must be between {_fmt(low)} and {_fmt(high)}{u}"
        )
    return v
