"""The planner's inlet drives: exact modal responses to the inlet, in numpy (no JAX).

With pressure coordinates ``B_m = b_m − c_m P_in`` that obey ``B_m' = −λ_m B_m − c_m P_in'``
and the ringing phasors ``ρ_n(T) = ∫₀^T e^{p_n(T−s)} dP_in(s)`` of the beam poles, every
modal amplitude the tails need is a first-order response ``z' = −r z + P_in'`` to the inlet's
changes: in closed form for sums of exponentials (:func:`closed_drive`, :func:`drive_parts`)
and by exact first-order hold on a fine grid otherwise (:func:`propagate`, bumps and samples).
"""

from __future__ import annotations

import numpy as np

from .._core._inlets import Bump, Release, Samples, Sine, SmoothedRelease, SmoothedStep, Step

__all__ = [
    "T_EVAL",
    "closed_drive",
    "drive_parts",
    "evaluation_subset",
    "exponential_terms",
    "fine_grid",
    "inlet_on_grid",
    "inlet_pieces",
    "propagate",
]

T_EVAL = 1024  # most output times (or frequencies) an estimate is evaluated at


def exponential_terms(inlet):
    """``(c, s)`` numpy with ``P_in = Re Σ c_k e^{s_k T}`` for T > 0, or None."""
    a = float(getattr(inlet, "amplitude", 0.0))
    if isinstance(inlet, Step):
        return np.array([a + 0j]), np.array([0j])
    if isinstance(inlet, Release):
        return np.array([0j]), np.array([0j])
    if isinstance(inlet, SmoothedStep):
        return np.array([a + 0j, -a + 0j]), np.array([0j, -1.0 / float(inlet.delta) + 0j])
    if isinstance(inlet, SmoothedRelease):
        return np.array([a + 0j]), np.array([-1.0 / float(inlet.delta) + 0j])
    if isinstance(inlet, Sine):
        c = -1j * a * np.exp(1j * float(inlet.phase))
        return np.array([c]), np.array([1j * float(inlet.frequency)])
    terms = inlet.exponential_terms()
    if terms is None:
        return None
    return np.asarray(terms[0], complex).reshape(-1), np.asarray(terms[1], complex).reshape(-1)


def fine_grid(inlet, T):
    """A grid on which the inlet is piecewise linear to plotting accuracy (union with T)."""
    end = float(T[-1]) if len(T) else 0.0
    pts = [np.asarray(T, float), [0.0, end]]
    if isinstance(inlet, Sine):
        nu = float(inlet.frequency)
        n = int(min(20000, max(16, 32 * nu * end / (2 * np.pi))))
        pts.append(np.linspace(0.0, end, n + 1))
    elif isinstance(inlet, SmoothedStep | SmoothedRelease):
        d = float(inlet.delta)
        pts.append(np.minimum(d * np.linspace(0, 12, 193), end))
    elif isinstance(inlet, Bump):
        w = float(inlet.width)
        pts.append(np.minimum(w * np.linspace(0, 1, 257), end))
    elif isinstance(inlet, Samples):
        t = np.asarray(inlet.times, float)
        pts.append(t[t <= end])
    grid = np.unique(np.concatenate([np.asarray(p, float) for p in pts]))
    return grid[grid <= end] if end > 0 else np.zeros(1)


def inlet_on_grid(inlet, terms, grid):
    """``P_in`` on the grid for T > 0 (numpy for sums of exponentials)."""
    if terms is not None:
        c, s = terms
        return np.real(np.exp(np.multiply.outer(grid, s)) @ c)
    if isinstance(inlet, Bump):
        u = 2.0 * grid / float(inlet.width) - 1.0
        inside = np.abs(u) < 1.0
        u = np.where(inside, u, 0.0)
        return np.where(inside, float(inlet.amplitude) * np.exp(1.0 - 1.0 / (1.0 - u**2)), 0.0)
    if isinstance(inlet, Samples):
        times, values = np.asarray(inlet.times, float), np.asarray(inlet.values, float)
        return np.where(grid < times[0], 0.0, np.interp(grid, times, values))
    import jax.numpy as jnp

    return np.asarray(inlet(jnp.asarray(grid)), float)


def inlet_pieces(inlet, terms, grid):
    """Values on the grid, the jump at T = 0 (and at a late first sample)."""
    u = inlet_on_grid(inlet, terms, grid)
    level = float(inlet.initial_level)
    jumps = {0.0: (u[0] if not isinstance(inlet, Release) else 0.0) - level}
    if isinstance(inlet, Samples):
        t0 = float(np.asarray(inlet.times)[0])
        if t0 > 0:
            jumps = {0.0: 0.0, t0: float(np.asarray(inlet.values)[0])}
            u = np.where(grid < t0, 0.0, u)
    if isinstance(inlet, Release):
        u = np.zeros_like(u)
    return u, jumps


def closed_drive(rates, terms, jump, T):
    """Exact ``z' = −rate z + P_in'``, ``z(0⁻) = 0``, for ``P_in = Re Σ c e^{sT}`` after a jump.

    ``z(T) = J e^{−rT} + Σ_σ κ_σ (e^{σT} − e^{−rT})/(σ + r)`` over ``σ ∈ {s_k, s̄_k}`` with
    ``κ = c s/2`` and its conjugate (the derivative of the real part). Returns ``(n_T, K)``.
    """
    rates = np.asarray(rates, complex)
    c, s = terms
    sig = np.concatenate([s, np.conj(s)])
    kap = np.concatenate([0.5 * c * s, np.conj(0.5 * c * s)])
    Tc = T[:, None]
    decay = np.exp(-np.multiply.outer(T, rates))  # (n_T, K)
    z = jump * decay
    for sg, kp in zip(sig, kap, strict=True):
        if kp == 0:
            continue
        x = sg + rates  # (K,)
        xT = Tc * x[None, :]
        small = np.abs(xT) < 1e-4
        safe = np.where(x == 0, 1.0, x)
        direct = (np.exp(sg * Tc) - decay) / safe[None, :]
        series = Tc * decay * (1.0 + xT / 2.0 + xT**2 / 6.0)
        z = z + kp * np.where(small, series, direct)
    return np.where(Tc > 0, z, 0.0)


def drive_parts(rates, terms, jump):
    """``z(T) = hom e^{−rT} + Σ_σ forced_σ e^{σT}`` (T > 0) for the drive of :func:`closed_drive`.

    Returns ``(hom (K,), sigma (S,), forced (S, K))``. A pressure mode's share in the beam
    then follows each exponential with its own transfer factor ``R_n(s)``.
    """
    rates = np.asarray(rates, complex)
    c, s = terms
    sig = np.concatenate([s, np.conj(s)])
    kap = np.concatenate([0.5 * c * s, np.conj(0.5 * c * s)])
    keep = kap != 0
    sig, kap = sig[keep], kap[keep]
    x = sig[:, None] + rates[None, :]
    tiny = 1e-9 * np.maximum(np.abs(sig[:, None]), np.abs(rates[None, :]))
    x = np.where(np.abs(x) < tiny, tiny, x)  # confluent σ = −r: the limit, nudged
    forced = kap[:, None] / x
    return jump - forced.sum(axis=0), sig, forced


def propagate(rates, grid, u, jumps, T):
    """Exact ``z' = −rate z + u'`` (u piecewise linear + jumps) sampled at T; ``(n_T, K)``."""
    rates = np.asarray(rates)
    z = np.zeros(rates.shape, dtype=np.result_type(rates, float))
    out = np.zeros((len(T), rates.size), dtype=z.dtype)
    t_index = np.searchsorted(grid, T)
    jump_at = {int(np.searchsorted(grid, t)): J for t, J in jumps.items() if J != 0.0}
    k = 0
    for i in range(len(grid)):
        if i > 0:
            dt = grid[i] - grid[i - 1]
            if dt > 0:
                slope = (u[i] - u[i - 1]) / dt
                x = rates * dt
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    gain = np.where(
                        np.abs(x) < 1e-8, dt, -np.expm1(-x) / np.where(rates == 0, 1, rates)
                    )
                z = np.exp(-x) * z + slope * gain
        if i in jump_at:
            z = z + jump_at[i]
        while k < len(T) and t_index[k] == i:
            out[k] = z if T[k] > 0 else 0.0  # T = 0 is the rest state, before any jump
            k += 1
    return out


def evaluation_subset(values):
    """At most T_EVAL entries: the first quarter in order, the rest evenly spread."""
    if values.size <= T_EVAL:
        return values
    head = T_EVAL // 4
    rest = np.linspace(head, values.size - 1, T_EVAL - head).round().astype(int)
    return values[np.unique(np.concatenate([np.arange(head), rest]))]


# -- tails ------------------------------------------------------------------------------------
