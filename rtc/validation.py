"""Argument checks that name the argument, the value and what would be valid."""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

E = TypeVar("E", bound=Exception)


def finite_float(name: str, value: object, *, error: type[Exception] = ValueError,
                 positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a float, or raise ``error`` naming ``name``.

    Args:
        name: the parameter's name, as the user wrote it.
        value: the value to check (bool is rejected: ``True`` is not a number).
        error: exception class to raise (an rtc ``ValueError`` subclass).
        positive: require ``value > 0``.
        nonnegative: require ``value >= 0``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise error(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    x = float(value)
    if not math.isfinite(x):
        raise error(f"{name} must be finite, got {x!r}")
    if positive and not x > 0:
        raise error(f"{name} must be > 0, got {x!r}")
    if nonnegative and not x >= 0:
        raise error(f"{name} must be >= 0, got {x!r}")
    return x


def finite_array(name: str, value: object, *, shape: tuple[int, ...] | None = None,
                 error: type[Exception] = ValueError) -> np.ndarray:
    """Return ``value`` as a float array of ``shape`` with finite entries, or raise ``error``."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be an array of real numbers, got {value!r}") from None
    if shape is not None and a.shape != shape:
        raise error(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise error(f"{name} must be finite, got {a!r}")
    return a
