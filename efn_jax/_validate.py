"""Input checks shared by the public API.

Checks run on concrete values only: inside ``jit``/``grad`` the arguments are tracers whose
values are unknown, and the public entry points have already checked them before tracing.
"""

from __future__ import annotations

import jax
import numpy as np

__all__ = ["check_positive", "check_range", "check_real", "check_time_grid", "is_concrete"]


def is_concrete(*values) -> bool:
    """True when no argument is a JAX tracer (so its value can be inspected)."""
    return not any(isinstance(v, jax.core.Tracer) for v in values)


def _as_float_array(name: str, value) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    return array


def _describe(array: np.ndarray):
    return float(array) if array.ndim == 0 else array.tolist()


def check_real(name: str, value, shape=()) -> None:
    """Raise unless ``value`` is finite real with the given shape (``None``: any shape)."""
    if not is_concrete(value):
        return
    array = _as_float_array(name, value)
    if shape is not None and array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {_describe(array)}")


def check_positive(name: str, value, what: str = "a positive number", shape=()) -> None:
    """Raise unless ``value`` is finite and ``> 0``."""
    if not is_concrete(value):
        return
    array = _as_float_array(name, value)
    if shape is not None and array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got shape {array.shape}")
    if not (np.all(np.isfinite(array)) and np.all(array > 0)):
        raise ValueError(f"{name} must be {what} (finite, > 0), got {_describe(array)}")


def check_range(
    name: str, value, low=-np.inf, high=np.inf, *, closed_low=True, closed_high=True, shape=()
) -> None:
    """Raise unless every entry of ``value`` is finite and lies in the stated interval."""
    if not is_concrete(value):
        return
    array = _as_float_array(name, value)
    if shape is not None and array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got shape {array.shape}")
    ok = np.isfinite(array)
    ok &= (array >= low) if closed_low else (array > low)
    ok &= (array <= high) if closed_high else (array < high)
    if not np.all(ok):
        interval = f"{'[' if closed_low else '('}{low}, {high}{']' if closed_high else ')'}"
        raise ValueError(f"{name} must be finite and in {interval}, got {_describe(array)}")


def check_time_grid(name: str, T) -> np.ndarray:
    """Check a 1-D grid of finite, non-decreasing, non-negative times; return it as numpy."""
    array = _as_float_array(name, T)
    if array.ndim == 0:
        array = array[None]
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array of times, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite; entry {int(np.argmin(np.isfinite(array)))}")
    if np.any(array < 0):
        raise ValueError(f"{name} must be >= 0 (the inlet starts at T = 0), got {array.min()!r}")
    if np.any(np.diff(array) < 0):
        raise ValueError(f"{name} must be non-decreasing")
    return array
