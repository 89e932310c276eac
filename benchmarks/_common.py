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
from efn_jax._system import DiagonalSystem, assemble_outputs  # noqa: E402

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
def _coupling_and_unit_outputs(m, X):
    """The coupling, and the library's outputs at X of the unit states ``a_n``, ``b_m``, ``u``.

    One compiled function rather than op by op: the same operations (the coupling,
    :meth:`DiagonalSystem.from_model`, the output operators, ``assemble_outputs``), compiled
    once instead of dispatching and compiling each of their few hundred primitives.
    """
    coupling = m.coupling()
    system = DiagonalSystem.from_model(m)
    N, M = coupling.j.shape
    rows = N + M + 1
    a = jnp.zeros((rows, N)).at[:N].set(jnp.eye(N))
    b = jnp.zeros((rows, M)).at[N : N + M].set(jnp.eye(M))
    u = jnp.zeros(rows).at[-1].set(1.0)
    return coupling, assemble_outputs(system, m.output_operators(X), a, b, u)[0]


def state_space(m, X=1.0):
    """The model as ``x' = A x + B u``, ``y = C x + D u`` (numpy), state ``(a, a', b)``.

    ``A = [[0, I, 0], [−diag(ω²), −2ζI, −diag(ω²) K j], [0, 0, −diag(λ)]]``,
    ``B = (0, −ω² K h, λ c)``; C and D are read off :func:`efn_jax._system.assemble_outputs`
    (linear in ``(a, b, u)``) applied to unit vectors, so the outputs are the library's.
    """
    X = jnp.atleast_1d(jnp.asarray(X, jnp.result_type(float)))
    coupling, total = _coupling_and_unit_outputs(m, X)
    omega2 = np.asarray(coupling.omega, np.float64) ** 2
    lam = np.asarray(coupling.lam, np.float64)
    c = np.asarray(coupling.c, np.float64)
    h = np.asarray(coupling.h, np.float64)
    j = np.asarray(coupling.j, np.float64)
    K = float(m.gain)
    zeta = float(m.zeta)
    N, M = j.shape
    n = 2 * N + M
    A = np.zeros((n, n))
    A[:N, N : 2 * N] = np.eye(N)
    A[N : 2 * N, :N] = -np.diag(omega2)
    A[N : 2 * N, N : 2 * N] = -2.0 * zeta * np.eye(N)
    A[N : 2 * N, 2 * N :] = -omega2[:, None] * K * j
    A[2 * N :, 2 * N :] = -np.diag(lam)
    B = np.concatenate([np.zeros(N), -omega2 * K * h, lam * c])
    total = np.asarray(total, np.float64)
    C = np.concatenate([total[:N].T, np.zeros((X.shape[0], N)), total[N : N + M].T], axis=1)
    D = total[-1][:, None]
    return A, B[:, None], C, D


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
