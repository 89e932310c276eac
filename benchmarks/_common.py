"""Shared helpers of the benchmarks: environment, timing, errors, the modal state-space model.

Timing rules (issue 6): the first call compiles and is reported separately (``compile_s`` =
first call − median); the rest are ``jax.block_until_ready``'d repeats whose median is the
cost. Calls faster than ~2 ms are looped so that one repeat lasts a few milliseconds.
"""

from __future__ import annotations

import contextlib
import datetime
import math
import os
import platform
import time

import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import efn_jax as ej  # noqa: E402

# Sizes of each mode: "full" (the recorded run), "quick" (validation), "tiny" (the smoke test).
MODES = ("full", "quick", "tiny")
ZETA = 0.11


def environment(mode):
    """Device, versions, dtype, CPU count and date of this run."""
    device = jax.devices()[0]
    try:
        import scipy

        scipy_version = scipy.__version__
    except ImportError:  # pragma: no cover
        scipy_version = None
    try:
        import control

        control_version = control.__version__
    except ImportError:
        control_version = None
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover
        load = None
    return {
        "mode": mode,
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "device": f"{device.platform}: {device.device_kind}",
        "jax": jax.__version__,
        "numpy": np.__version__,
        "scipy": scipy_version,
        "control": control_version,
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "load_avg_1min_at_start": load,
        "dtype": "float64 (x64 on), float32 rows marked",
    }


def _block(out):
    leaves = jax.tree_util.tree_leaves(out)
    for leaf in leaves:
        if isinstance(leaf, jax.Array):
            leaf.block_until_ready()
    return out


def bench(fn, repeats=5, budget_s=20.0, min_repeat_s=2e-3):
    """Time ``fn()``: compile (first call) separately, then the median of repeats.

    Returns ``(stats, output)`` with stats ``{"time_s", "compile_s", "first_s", "repeats",
    "inner"}``. Repeats stop early once ``budget_s`` is spent (at least one is always taken).
    """
    t0 = time.perf_counter()
    out = _block(fn())
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    _block(fn())
    one = time.perf_counter() - t0
    inner = 1 if one >= min_repeat_s else min(1000, math.ceil(min_repeat_s * 2 / max(one, 1e-7)))
    times = [one] if inner == 1 else []
    spent = one
    while len(times) < repeats and (spent < budget_s or not times):
        t0 = time.perf_counter()
        for _ in range(inner):
            _block(fn())
        elapsed = time.perf_counter() - t0
        spent += elapsed
        times.append(elapsed / inner)
    median = float(np.median(times))
    return {
        "time_s": median,
        "compile_s": max(first - median, 0.0),
        "first_s": first,
        "repeats": len(times),
        "inner": inner,
    }, out


@contextlib.contextmanager
def float32():
    """Run a block with x64 off (float32 defaults); restores float64 afterwards."""
    jax.config.update("jax_enable_x64", False)
    try:
        yield
    finally:
        jax.config.update("jax_enable_x64", True)


def max_error(value, reference):
    """``max |value − reference|`` (both real arrays of the same shape), as a float."""
    return float(np.max(np.abs(np.asarray(value, np.float64) - np.asarray(reference, np.float64))))


def fit_exponent(sizes, times):
    """Slope of log(time) against log(size) (least squares), with the sizes used."""
    sizes = np.asarray(sizes, float)
    times = np.asarray(times, float)
    slope = np.polyfit(np.log(sizes), np.log(times), 1)[0]
    return float(slope)


def peak_flops(n=2048, dtype=jnp.float64, repeats=5):
    """Measured flop rate of an ``n × n`` matmul (2n³ flops) in this process."""
    key = jax.random.PRNGKey(0)
    a = jax.random.normal(key, (n, n), dtype)
    b = jax.random.normal(jax.random.PRNGKey(1), (n, n), dtype)
    matmul = jax.jit(jnp.matmul)
    stats, _ = bench(lambda: matmul(a, b), repeats=repeats)
    return 2.0 * n**3 / stats["time_s"], stats


def model(tau, n_modes, n_pressure_modes, layout=None, **config):
    return ej.Model(
        tau=tau,
        zeta=ZETA,
        gain=1.0,
        layout=layout if layout is not None else ej.Uniform(1.0),
        n_modes=n_modes,
        n_pressure_modes=n_pressure_modes,
        **config,
    )


@eqx.filter_jit
def closed_all_fields(m, inlet, T, X):
    """``ej.response(m, inlet, T, X, method="closed")``, every field, as one compiled function.

    What the benchmarks time as "closed (jit)": the coupling, the residues and the evaluation,
    with the model, the times and the points traced (so the program carries the model's
    run-time value checks, a host callback per call).
    """
    return ej.response(m, inlet, T, X, method="closed")


@eqx.filter_jit
def frf_all_fields(m, nu, X):
    """``ej.frf(m, nu, X)``, every field, as one compiled function (see :func:`closed_all_fields`)."""
    return ej.frf(m, nu, X)


def state_space(m, X=1.0):
    """The model as ``x' = A x + B u``, ``y = C x + D u`` in numpy float64: the deflection at
    X of :func:`efn_jax.state_space` (state ``(a, a', b)``)."""
    ss = ej.state_space(m, X)
    return tuple(np.asarray(matrix, np.float64) for matrix in (ss.A, ss.B, ss.C, ss.D))


def fmt(x, digits=3):
    """Compact number formatting for the markdown tables."""
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return "yes" if x else "no"
    if x == 0:
        return "0"
    if not np.isfinite(x):
        return str(x)
    if abs(x) >= 1e4 or abs(x) < 1e-2:
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"
