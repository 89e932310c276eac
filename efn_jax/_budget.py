"""Resource guards: estimate memory from the static sizes before allocating anything.

A request whose working set would exceed the budget is refused with one line that gives the
estimate and the knob to turn, instead of asking XLA for terabytes. The budget is half of the
machine's physical memory, or ``EFN_JAX_MEMORY_BUDGET`` (bytes, or with a unit: ``"2GB"``,
``"512MiB"``).
"""

from __future__ import annotations

import os
import re

__all__ = ["ResourceError", "check_memory", "memory_budget"]

_UNITS = {
    "": 1,
    "b": 1,
    "kb": 1e3,
    "mb": 1e6,
    "gb": 1e9,
    "tb": 1e12,
    "kib": 2**10,
    "mib": 2**20,
    "gib": 2**30,
    "tib": 2**40,
}


class ResourceError(ValueError):
    """A computation refused before it started because it would exceed the resource budget."""


def _physical_memory() -> int:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 * 2**30


def memory_budget() -> int:
    """The memory budget in bytes (module docstring)."""
    text = os.environ.get("EFN_JAX_MEMORY_BUDGET", "").strip()
    if not text:
        return _physical_memory() // 2
    match = re.fullmatch(r"([0-9.eE+]+)\s*([a-zA-Z]*)", text)
    if not match or match.group(2).lower() not in _UNITS:
        raise ValueError(
            f"EFN_JAX_MEMORY_BUDGET must be a size such as 2GB or 512MiB, got {text!r}"
        )
    return int(float(match.group(1)) * _UNITS[match.group(2).lower()])


def _gb(n_bytes: float) -> str:
    return f"{n_bytes / 1e9:.3g} GB"


def check_memory(what: str, n_bytes: float, knob: str) -> None:
    """Raise :class:`ResourceError` when ``n_bytes`` exceeds :func:`memory_budget`.

    Args:
        what: the computation, e.g. ``"method='lti' on 1e12 grid points"``.
        n_bytes: its estimated working set in bytes.
        knob: what to change, e.g. ``"increase max_step"``.
    """
    budget = memory_budget()
    if n_bytes > budget:
        raise ResourceError(
            f"{what} would need about {_gb(n_bytes)} of memory, more than the budget of "
            f"{_gb(budget)} (EFN_JAX_MEMORY_BUDGET): {knob}"
        )
