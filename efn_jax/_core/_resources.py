"""Resource guards: estimate memory and work from the static sizes before running anything.

A request whose working set or run time would exceed the budget is refused with one line that
gives the estimate and the knob to turn (:class:`ResourceError`, a ``ValueError``: the CLI
exits 2), instead of asking XLA for terabytes or running for hours.

* Memory: half of the machine's physical memory, or ``EFN_JAX_MEMORY_BUDGET`` (bytes, or with
  a unit: ``"2GB"``, ``"512MiB"``).
* Work: ``EFN_JAX_WORK_BUDGET`` seconds (default 300; ``"90"``, ``"90s"``, ``"5min"``,
  ``"1h"``), or flop-equivalents with the unit ``flop`` (``"1e12flop"``). Estimated run times
  are flop-equivalent counts (transcendental calls weighted ``TRANSCENDENTAL``, as in the
  planner's cost model) at ``FLOP_RATE`` per second, plus ``STEP_OVERHEAD_S`` per step of a
  sequential time loop (lti's scan, the diffrax solvers, fd). The constants are conservative
  for one loaded CPU core; on an accelerator the flop rate is ``ACCELERATOR_FLOP_RATE``.

The per-method estimates are the solvers' (:mod:`efn_jax._solvers._costs`); this module
holds the budgets, the generic checks and the cost of preparing a model's coupling.
"""

from __future__ import annotations

import math
import os
import re
from typing import Any, Protocol

import numpy as np

__all__ = [
    "ResourceError",
    "check_memory",
    "check_prepare",
    "check_work",
    "memory_budget",
    "prepare_estimate",
    "work_budget",
]

#: flop-equivalents per second assumed on a CPU (one loaded core; XLA's matmuls run faster,
#: its elementwise loops slower)
FLOP_RATE = 2e9
#: flop-equivalents per second assumed on a GPU/TPU
ACCELERATOR_FLOP_RATE = 2e11
#: seconds per step of a sequential loop (XLA while/scan iteration on CPU)
STEP_OVERHEAD_S = 2e-5
#: flop-equivalents of one exp/sin/cos call (the planner's weight)
TRANSCENDENTAL = 8.0
_WORK_DEFAULT_S = 300.0
_TIME_UNITS = {"": 1.0, "s": 1.0, "min": 60.0, "h": 3600.0}
_BLOCK = 2**21  # entries of one blocked table (efn_jax._model, efn_jax._poles)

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


# -- work ------------------------------------------------------------------------------------
def flop_rate() -> float:
    """The assumed flop-equivalent rate of the default JAX backend (module docstring)."""
    try:
        import jax

        backend = jax.default_backend()
    except Exception:  # pragma: no cover - no backend at all
        backend = "cpu"
    return FLOP_RATE if backend == "cpu" else ACCELERATOR_FLOP_RATE


def work_budget() -> tuple[float, str]:
    """The work budget: ``(value, unit)`` with unit ``"s"`` or ``"flop"`` (module docstring)."""
    text = os.environ.get("EFN_JAX_WORK_BUDGET", "").strip()
    if not text:
        return _WORK_DEFAULT_S, "s"
    match = re.fullmatch(r"([0-9.eE+]+)\s*([a-zA-Z]*)", text)
    unit = match.group(2).lower() if match else ""
    if match and unit in ("flop", "flops"):
        return float(match.group(1)), "flop"
    if not match or unit not in _TIME_UNITS:
        raise ValueError(
            "EFN_JAX_WORK_BUDGET must be seconds such as 300, 90s, 5min, 1h, or flop-equivalents"
            f" such as 1e12flop, got {text!r}"
        )
    return float(match.group(1)) * _TIME_UNITS[unit], "s"


def _seconds(flops: float, steps: float = 0.0) -> float:
    return flops / flop_rate() + steps * STEP_OVERHEAD_S


def check_work(what: str, flops: float, knob: str, steps: float = 0.0) -> None:
    """Raise :class:`ResourceError` when the estimated work exceeds :func:`work_budget`.

    Args:
        what: the computation, e.g. ``"method='closed' with N=20, M=100000"``.
        flops: its flop-equivalent count (transcendental calls weighted).
        knob: what to change.
        steps: sequential loop steps (each costs ``STEP_OVERHEAD_S`` on top of its flops).
    """
    budget, unit = work_budget()
    seconds = _seconds(flops, steps)
    if unit == "flop":
        if flops > budget:
            raise ResourceError(
                f"{what} would take about {flops:.3g} flop-equivalents, more than the work "
                f"budget of {budget:.3g} (EFN_JAX_WORK_BUDGET): {knob}"
            )
        return
    if seconds > budget:
        raise ResourceError(
            f"{what} would take about {_duration(seconds)} ({flops:.3g} flop-equivalents"
            + (f", {steps:.3g} sequential steps" if steps else "")
            + f"), more than the work budget of {_duration(budget)} (EFN_JAX_WORK_BUDGET): "
            + knob
        )


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "forever"
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    if seconds < 2 * 86400 * 365:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / (86400 * 365):.3g} years"


# -- estimates ---------------------------------------------------------------------------------
class SizedModel(Protocol):
    """What the estimates read of a model: its static sizes (a Model, without importing it)."""

    n_modes: int
    n_pressure_modes: int
    order: int

    @property
    def panels(self) -> int: ...

    @property
    def layout(self) -> Any: ...


def _counts(model: SizedModel) -> tuple[int, int, int]:
    """``(N, M, Q)`` of a Model: beam modes, pressure modes, quadrature nodes of its rule."""
    N, M = int(model.n_modes), int(model.n_pressure_modes)
    Q = 2 * int(model.order) * int(model.panels) * max(1, _layout_pieces(model.layout))
    return N, M, Q


def _layout_pieces(layout: Any) -> int:
    try:
        return len(np.asarray(layout.breakpoints(), float).reshape(-1)) + 1
    except Exception:
        return 1


def prepare_estimate(model: SizedModel, P: int, n_fields: int) -> tuple[float, float]:
    """``(flops, bytes)`` of preparing ``model`` at P points (coupling and output operators)."""
    N, M, Q = _counts(model)
    W = TRANSCENDENTAL
    # _modes.pressure_mode_projection: 4Q√M sines by angle addition, then (N + P)·M·Q
    # multiply–adds; its tables are (2Q, √M) and blocks of the (√M, 2Q) left factor.
    root = math.sqrt(M) + 1.0
    flops = 4.0 * (N + P) * M * Q + 4.0 * W * root * Q + 2.0 * N * M * P * n_fields
    entries = (
        N * M
        + 3.0 * P * M
        + 3.0 * Q * N
        + 4.0 * P * Q  # the (P, Q) integration weights of I₂ and their blocked products
        + 4.0 * Q * root
        + 2.0 * min(2.0 * Q * root, _BLOCK)
    )
    return flops, 8.0 * entries


def _evaluation(
    n: int, N: int, M: int, O_cols: int, complex_out: bool = False
) -> tuple[float, float]:
    W = TRANSCENDENTAL
    flops = n * (M + 2.0 * N) * 2.0 * O_cols + W * n * (M + N)
    width = M + 2.0 * N
    entries = 3.0 * min(n * width, _BLOCK) + (6.0 if complex_out else 3.0) * n * O_cols
    return flops * (2.0 if complex_out else 1.0), 8.0 * entries


def _knob_modes(N: int, M: int) -> str:
    return (
        f"lower n_pressure_modes (M={M}) or n_modes (N={N}) — efn_jax.plan / [solver] "
        'n_modes, n_pressure_modes = "auto" choose the smallest that meet an accuracy target'
    )


def check_prepare(model: SizedModel, P: int = 1, n_fields: int = 1, what: str = "prepare") -> None:
    """Refuse preparing ``model`` (its coupling and output operators at P points) when the
    estimate exceeds the budget: :func:`efn_jax.prepare`, :meth:`Model.coupling`.

    Raises:
        ResourceError: with the estimate and the knob.
    """
    N, M, Q = _counts(model)
    flops, mem = prepare_estimate(model, P, n_fields)
    label = f"{what} with N={N}, M={M} ({Q} quadrature nodes)" + (f" at {P} points" if P else "")
    knob = (f"pass fewer points, or {_knob_modes(N, M)}") if P else _knob_modes(N, M)
    check_memory(label, mem, knob)
    check_work(label, flops, knob)
