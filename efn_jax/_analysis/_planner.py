"""Model selection: the cheapest model that meets a scene's accuracy target (docs/physics.md).

``plan(model, inlet, T | nu, X, tolerance)`` picks a method, names the regime, and chooses the
numbers of beam modes N and pressure modes M from a-priori estimates of the truncation error,
all relative to the scene's static scale ``S₀ = |K| max_X |I₂[Φ](X)| · max |P_in|`` (for an
FRF, per unit inlet amplitude). The planner never compiles or runs a model: every quantity
below is a closed form of the modal structure (:mod:`efn_jax._model`) evaluated with numpy —
``α_n`` and ``Ψ_n`` in their overflow-free form, the layout integrals ``j_nm``, ``d_m(X)`` on a
layout-adapted Gauss–Legendre rule, and the modal drives in closed form (sums of exponentials)
or by exact first-order hold (bumps, samples). With pressure coordinates ``B_m = b_m − c_m P_in``
that obey ``B_m' = −λ_m B_m − c_m P_in'`` whatever M is:

* **beam tail** — dropping modes ``n > N`` drops their dynamic amplitude ``A_n = a_n + q_n``:
  ``e_N = max_{T,X} |Σ_{n>N} Ψ_n(X) A_n(T)|``. For a time response ``A_n(T) ≈ Re[q̂_n ρ_n(T)] +
  Σ_m K j_nm R_n(−λ_m) B_m(T)``, where ``ρ_n(T) = ∫₀^T e^{p_n(T−s)} dP_in(s)`` is the
  ringing phasor of mode n (pole ``p_n = −ζ + iω_d``) driven by the inlet's changes,
  ``q̂_n`` the modal excitation at resonance or at the inlet's own frequency (the larger),
  and the second term the transient of the pressure poles filtered by the
  acceleration-input factor ``R_n(s) = (s² + 2ζs)/(s² + 2ζs + ω_n²)``. For an FRF
  ``e_N = Σ_{n>N} |Ψ_n| max_ν |q_n(ν) R_n(iν)|``. Beyond the ``N_MAX`` examined modes the
  tail is continued as a power law.
* **pressure tail** — the truncated model holds pressure modes ``m > M`` in equilibrium
  (``B_m ≡ 0``); the neglected part is ``K Σ_{m>M} B_m e_m(X)`` with
  ``e_m = d_m − Σ_{n≤N} j_nm R_n Ψ_n(X)`` (the pressure mode's quasi-static deflection less
  what the retained beam modes absorb), plus the ringing the equilibrated modes would have
  excited in the retained beam modes. That ringing ``|Σ_{n≤N} Ψ_n Re[Δq̂_n ρ_n]|`` is added
  to the equilibrium part in magnitude (triangle inequality): its phase against that part is
  only approximated, and each retained mode rings with the error of the equilibrated
  pressure, so at fixed M the true error can grow with N. A signed sum let the ringing cancel
  the equilibrium part and underestimated the tail 1.4–2× (quasi-static step at M = 103,
  Chebyshev layout under a sine at M = 2). After a step this is the initial layer of
  duration ``τ/β_M²`` with its Gibbs error ``~0.2K/M``, so an early first output time and a
  large τ demand many modes. Beyond the ``M_C`` computed modes, ``|e_m| ∝ 1/β_m`` and
  ``B_m`` is extrapolated from the inlet's jumps and slope.

The tails are evaluated as reverse cumulative sums over modes, in blocks of output times (or
frequencies), so memory stays ``O(block · N_MAX · M_C)``; scenes with more than ``T_EVAL``
output times are estimated on a subset that keeps the earliest times (the initial layer) and
an even spread of the rest.

The cost model (:func:`cost_model`) counts the flops of building and evaluating a truncated
model as the pole–residue core does (:mod:`efn_jax._poles`): the layout integrals, the residues at the
P outputs and ``n`` evaluations of ``M + 2N`` poles, transcendental calls weighted. It is
deterministic, so plans are reproducible. With ``verify=True`` the plan is also checked a
posteriori against ``(2N, 2M)`` (that one compiles two models).
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict

import numpy as np

from .._core._inlets import Bump, Inlet, Release, Samples, Sine, SmoothedRelease, SmoothedStep, Step
from .._core._layouts import DEFAULT_ORDER, Chebyshev, ModeIsolating, Sampled, Segments, Uniform
from .._core._model import MAX_MODES, MAX_PRESSURE_MODES, Model, default_panels
from .._core._modes import _eigenvalues_float64, _shape_from_alpha
from .._core._quadrature import _antiderivative_basis, _gauss_legendre
from .._core._validate import suggest
from .._solvers._response import METHODS
from ._beam_choice import beam_request, check_request, choose_beam, reference_beam
from ._plan import Plan

__all__ = ["Plan", "cost_model", "plan"]

N_MAX = 48  # beam modes examined by the estimates
M_C = 512  # pressure modes computed exactly by the estimates (quadrature-resolved)
M_HI = 400_000  # largest M considered
T_EVAL = 1024  # most output times (or frequencies) an estimate is evaluated at
TRANSCENDENTAL = 8.0  # flop-equivalents of one exp/sin/cos call in the cost model
# Plans aim at MARGIN·tolerance: the tails are estimates, not bounds (on the test suite the
# true error is 0.3–1.2× the estimate at the chosen counts, the most for slow inlets with
# M ≤ 2, where the pressure modes' share in the beam is only approximated).
MARGIN = 0.8
REGIMES = ("inviscid", "coupled", "quasi-static")
# Candidate pressure-mode counts within the exactly computed ones: every M up to 64, then
# steps of ~6 %, finer than the factor 2 of cost the plan is allowed to lose.
M_CANDIDATES = np.unique(
    np.concatenate([np.arange(1, 65), np.geomspace(64, M_C, 36).round().astype(int)])
)


def panels_for(n_pressure_modes: int) -> int:
    """Panels whose 12-node Gauss rule resolves ``sin(β_M X_f)`` (the Model's own default)."""
    return default_panels(n_pressure_modes)


def cost_model(N, M, n_T, P=1):
    """Flop-equivalent cost of building a truncated model and evaluating it (deterministic).

    ``N·M·Q + W·M·Q`` for the layout integrals ``j_nm`` on ``Q = 2·12·panels(M)`` quadrature
    nodes (the sines are transcendental calls of weight ``W``), ``N·M·P`` for the residues at
    the P outputs, and ``n_T·(M + 2N)·P + W·n_T·(M + N)`` for evaluating the pole–residue sum
    at ``n_T`` times or frequencies (one real exponential per pressure pole, one complex
    rotation per beam pair). Broadcasts over array arguments.
    """
    N, M = np.asarray(N, float), np.asarray(M, float)
    Q = 2.0 * DEFAULT_ORDER * np.maximum(64.0, np.ceil(np.pi * M / 12.0))
    W = TRANSCENDENTAL
    cost = N * M * Q + W * M * Q + N * M * P + n_T * (M + 2 * N) * P + W * n_T * (M + N)
    return cost if cost.ndim else float(cost)


# -- modal data (numpy closed forms; no JAX) ------------------------------------------------
def _shape(X, alpha, derivative):
    """``Ψ^{(k)}(X)`` in the overflow-free form of :mod:`efn_jax._modes`, numpy float64."""
    return _shape_from_alpha(X, alpha, derivative, xp=np)


def _layout_values(layout, x):
    """``Φ(x)`` in numpy for the library's layouts; any other layout is evaluated once by JAX."""
    if isinstance(layout, Uniform):
        return np.full(x.shape, float(layout.value))
    if isinstance(layout, Segments):
        inner = np.asarray(layout.edges[1:-1], float)
        return np.asarray(layout.values, float)[np.searchsorted(inner, x, side="right")]
    if isinstance(layout, Chebyshev):
        return np.polynomial.chebyshev.chebval(2.0 * x - 1.0, np.asarray(layout.coefficients))
    if isinstance(layout, ModeIsolating):
        alpha = _eigenvalues_float64(layout.mode)[-1:]
        return float(layout.scale) * _shape(x[..., None], alpha, 2)[..., 0]
    if isinstance(layout, Sampled):
        return np.interp(x, np.asarray(layout.X), np.asarray(layout.values, float))
    import jax.numpy as jnp

    return np.asarray(layout(jnp.asarray(x)), float)


@dataclasses.dataclass(frozen=True)
class _Modal:
    """Layout integrals of N_MAX beam and M_C pressure modes at the points Xe."""

    omega: np.ndarray  # (N,) α_n²
    beta: np.ndarray  # (M,)
    j: np.ndarray  # (N, M)
    h: np.ndarray  # (N,)
    psi: np.ndarray  # (P, N) Ψ_n(Xe)
    d: np.ndarray  # (P, M) I₂[Φ sin(β_m X_f)](Xe)
    i2_max: float  # max_X |I₂[Φ](X)|
    g: np.ndarray  # (N,) g_n = α_n⁻⁴ ∫ Φ Ψ_n'' dX
    psi_tip: np.ndarray  # (N,) Ψ_n(1)
    i2_tip: float  # I₂[Φ](1)


_CACHE: OrderedDict = OrderedDict()


def _modal_data(layout, length_ratio: float, Xe: np.ndarray) -> _Modal:
    """The τ-, ζ- and K-independent modal data, cached per layout, L/l and points."""
    import jax

    leaves, treedef = jax.tree_util.tree_flatten(layout)
    key = (
        str(treedef),
        tuple(np.asarray(v, float).tobytes() for v in leaves),
        float(length_ratio),
        Xe.tobytes(),
    )
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    data = _compute_modal(layout, length_ratio, Xe)
    _CACHE[key] = data
    if len(_CACHE) > 8:
        _CACHE.popitem(last=False)
    return data


def _compute_modal(layout, length_ratio, Xe):
    order = DEFAULT_ORDER
    t, w, to_coefficients = _gauss_legendre(order)
    # Sub-panels of width 1/(2·panels) (the Model's rule), cut at the layout's breakpoints and at
    # the output points, so that ∫₀^X over whole sub-panels is exact.
    edges = np.concatenate(
        [
            np.linspace(0.0, 1.0, 2 * panels_for(M_C) + 1),
            np.asarray(layout.breakpoints(), float).reshape(-1),
            Xe,
        ]
    )
    edges = np.unique(edges[(edges >= 0.0) & (edges <= 1.0)])
    edges = edges[np.concatenate([[True], np.diff(edges) > 1e-12])]
    edges[0], edges[-1] = 0.0, 1.0

    def nodes_of(edges):
        a, b = edges[:-1], edges[1:]
        return a[:, None] + (b - a)[:, None] * (t[None, :] + 1.0) / 2.0

    # |Φ| has a kink where Φ changes sign: cut the sub-panel there (bisection in numpy).
    nodes = nodes_of(edges)
    phi = _layout_values(layout, nodes)
    change = np.sign(phi[:, :-1]) * np.sign(phi[:, 1:]) < 0
    rows = np.flatnonzero(change.any(axis=1))
    if rows.size:
        first = np.argmax(change[rows], axis=1)
        lo, hi = nodes[rows, first], nodes[rows, first + 1]
        f_lo = _layout_values(layout, lo)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            f_mid = _layout_values(layout, mid)
            left = np.sign(f_mid) == np.sign(f_lo)
            lo, hi, f_lo = (
                np.where(left, mid, lo),
                np.where(left, hi, mid),
                np.where(left, f_mid, f_lo),
            )
        edges = np.unique(np.concatenate([edges, 0.5 * (lo + hi)]))
        nodes = nodes_of(edges)
        phi = _layout_values(layout, nodes)
    width = np.diff(edges)
    weights = 0.5 * width[:, None] * w[None, :]

    # channel coordinate X_f at the nodes: cumulative ∫|Φ| through the Legendre interpolant
    integration = _antiderivative_basis(t, order, xp=np) @ to_coefficients  # (Q, Q)
    density = np.abs(phi)
    panel_totals = np.sum(weights * density, axis=1)
    offsets = np.concatenate([[0.0], np.cumsum(panel_totals)])
    S = offsets[:-1, None] + 0.5 * width[:, None] * (density @ integration.T)
    S = S + length_ratio * nodes
    X_f = (S / (offsets[-1] + length_ratio)).reshape(-1)

    alpha = _eigenvalues_float64(N_MAX)
    beta = (2.0 * np.arange(1, M_C + 1) - 1.0) * np.pi / 2.0
    s = nodes.reshape(-1)
    wphi = (weights * phi).reshape(-1)
    curvature = _shape(s[:, None], alpha[None, :], 2) / alpha[None, :] ** 4  # (Q, N)
    sines = np.sin(X_f[:, None] * beta[None, :])  # (Q, M)
    weighted = wphi[:, None] * curvature
    j = weighted.T @ sines
    g = weighted.sum(axis=0)
    h = g - j @ (2.0 / beta)
    # d_m(X) = ∫₀^X (X − s) Φ(s) sin(β_m X_f(s)) ds: exact sums, X being sub-panel edges
    lever = np.where(s[None, :] < Xe[:, None], Xe[:, None] - s[None, :], 0.0)  # (P, Q)
    d = (lever * wphi[None, :]) @ sines
    psi = _shape(Xe[:, None], alpha[None, :], 0)
    # I₂[Φ] at every sub-panel edge: X ∫₀^X Φ − ∫₀^X ξΦ
    first = np.concatenate([[0.0], np.cumsum(np.sum(weights * phi, axis=1))])
    moment = np.concatenate([[0.0], np.cumsum(np.sum(weights * phi * nodes, axis=1))])
    i2 = edges * first - moment
    i2_max = float(np.max(np.abs(i2)))
    psi_tip = _shape(np.ones((1, 1)), alpha[None, :], 0)[0]
    return _Modal(
        omega=alpha**2,
        beta=beta,
        j=j,
        h=h,
        psi=psi,
        d=d,
        i2_max=i2_max,
        g=g,
        psi_tip=psi_tip,
        i2_tip=float(i2[-1]),
    )


# -- inlets -----------------------------------------------------------------------------------
def _exponential_terms(inlet):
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


def _fine_grid(inlet, T):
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


def _inlet_values(inlet, terms, grid):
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


def _inlet_pieces(inlet, terms, grid):
    """Values on the grid, the jump at T = 0 (and at a late first sample)."""
    u = _inlet_values(inlet, terms, grid)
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


def _closed_drive(rates, terms, jump, T):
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


def _drive_parts(rates, terms, jump):
    """``z(T) = hom e^{−rT} + Σ_σ forced_σ e^{σT}`` (T > 0) for the drive of :func:`_closed_drive`.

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


def _propagate(rates, grid, u, jumps, T):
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


def _evaluation_subset(values):
    """At most T_EVAL entries: the first quarter in order, the rest evenly spread."""
    if values.size <= T_EVAL:
        return values
    head = T_EVAL // 4
    rest = np.linspace(head, values.size - 1, T_EVAL - head).round().astype(int)
    return values[np.unique(np.concatenate([np.arange(head), rest]))]


# -- tails ------------------------------------------------------------------------------------
def _reverse_cumsum(a):
    """``Σ_{m ≥ k}`` along the last axis for k = 0..M (the last entry 0): ``(..., M + 1)``."""
    rev = np.cumsum(a[..., ::-1], axis=-1)[..., ::-1]
    return np.concatenate([rev, np.zeros(rev.shape[:-1] + (1,), rev.dtype)], axis=-1)


def _pressure_tail(K, B, d, psi, coupling, filt=None, ring=None, B_share=None, forced=None):
    """``max_{eval, X} (|K Σ_{m>M} B_m e_m| + |Σ_{n≤N} Ψ_n ring_n|)`` for every N and M.

    The ringing of the retained modes is added to the equilibrium part in magnitude (module
    docstring): the two must not cancel.

    Args:
        B: ``(n, M_C)`` pressure coordinates per evaluation (time or frequency).
        coupling: ``(N, M_C)`` the coefficient of B in the retained beam modes' share.
        filt: ``(n, N)`` optional per-evaluation factor of that share (the FRF's R_n(iν)).
        ring: ``(rho (n, N), tail_q (N, M_C + 1))`` optional ringing of retained modes.
        B_share, forced: the part of B that ``coupling`` applies to (default B) and the parts
            ``(wave (n, S), R (S, N), parts (S, M_C), Kj (N, M_C))`` that follow the inlet,
            whose share in the retained beam modes is ``Σ_σ wave_σ R_σn Σ_m Kj_nm parts_σm``.

    Returns:
        ``(N_MAX, len(M_CANDIDATES))``.
    """
    n = B.shape[0]
    P = psi.shape[0]
    block = max(1, int(1_000_000 // (N_MAX * M_CANDIDATES.size * max(P, 1))))
    out = np.zeros((N_MAX, M_CANDIDATES.size))
    if B_share is None:
        B_share = B
    if forced is not None:
        wave, R_sig, parts, Kj = forced
        G = _tails_at_candidates(parts, Kj)  # Σ_{m ≥ M} K j_nm parts_σm: (S, N, Mc)
    for start in range(0, n, block):
        sl = slice(start, start + block)
        direct = _tails_at_candidates(B[sl], K * d)  # (b, P, Mc)
        share = _tails_at_candidates(B_share[sl], coupling)  # (b, N, Mc)
        if forced is not None:
            share = share + np.real(np.einsum("ts,sn,snc->tnc", wave[sl], R_sig, G))
        if filt is not None:
            share = share * filt[sl, :, None]
        total = direct[:, :, None, :] - np.cumsum(psi[None, :, :, None] * share[:, None], axis=2)
        total = np.abs(total)
        if ring is not None:
            rho, tail_q = ring
            H = np.real(tail_q[None, :, M_CANDIDATES] * rho[sl, :, None])
            total = total + np.abs(np.cumsum(psi[None, :, :, None] * H[:, None], axis=2))
        out = np.maximum(out, np.max(total, axis=(0, 1)))
    return out


def _tails_at_candidates(B, rows):
    """``Σ_{m ≥ M} B_m rows_m`` for M in M_CANDIDATES: ``(n, R, Mc)``.

    One matrix product per block of modes between consecutive candidates, then a reverse
    cumulative sum over the blocks: no ``(n, R, M_C)`` intermediate.
    """
    dtype = np.result_type(B, rows)
    blocks = np.zeros((B.shape[0], rows.shape[0], M_CANDIDATES.size), dtype)
    single = np.flatnonzero(np.diff(M_CANDIDATES) == 1)  # blocks of one mode: a product
    modes = M_CANDIDATES[single]
    blocks[:, :, single] = B[:, None, modes] * rows[None, :, modes]
    for k in np.flatnonzero(np.diff(M_CANDIDATES) > 1):
        a, b = M_CANDIDATES[k], M_CANDIDATES[k + 1]
        blocks[:, :, k] = B[:, a:b] @ rows[:, a:b].T
    return np.cumsum(blocks[..., ::-1], axis=-1)[..., ::-1]


def _regime(tau, nu_max, alpha1):
    if tau * nu_max < 1e-3:
        return "inviscid"
    if tau * alpha1**2 > 1e3:
        return "quasi-static"
    return "coupled"


def plan(
    model: Model,
    inlet: Inlet | None = None,
    T=None,
    nu=None,
    X=1.0,
    tolerance: float = 1e-4,
    outputs=("deflection",),
    *,
    method: str | None = None,
    regime: str | None = None,
    n_modes: int | None = None,
    n_pressure_modes: int | None = None,
    beam: str = "auto",
    rotary_inertia: float | None = None,
    shear_flexibility: float | None = None,
    verify: bool = False,
) -> Plan:
    """Choose the cheapest (method, N, M) whose estimated error meets ``tolerance``.

    No model is compiled or run (module docstring): a plan costs milliseconds.

    Args:
        model: the :class:`Model` (its τ, ζ, K, layout; its N and M are ignored).
        inlet: the inlet of a time response (default ``Step(1)`` when ``T`` is given).
        T: output times of a time response. Without ``T`` and ``nu`` the scene is a unit step
            observed on ``linspace(0, 20, 201)``.
        nu: frequencies of an FRF (takes precedence over ``T``).
        X: output points.
        tolerance: target for ``max |D − D_∞|`` relative to the static scale S₀ (the plan's
            estimate meets ``MARGIN·tolerance``).
        outputs: requested outputs (``"deflection"``, ``"tip"``, ``"pressure"``): only the
            deflection is estimated; ``"pressure"`` only asks for at least the same M.
        method: override of the method (one of :data:`efn_jax.METHODS`); the rest is chosen
            around the overrides.
        regime: override of the regime (``"inviscid"``, ``"coupled"`` or ``"quasi-static"``).
        n_modes: override of N.
        n_pressure_modes: override of M (with ``n_modes`` also given, the plan is the
            estimate of that model).
        beam: ``"auto"`` (default), ``"euler-bernoulli"`` or ``"timoshenko"``. ``"auto"``
            chooses Timoshenko when the estimated error of an Euler–Bernoulli model of the
            real beam (:func:`efn_jax.beam_theory_error_estimate` of the model with the
            planned N, over the horizon ``T[-1]`` — or, for an FRF, the band — counting the
            modes with ``ω_n ≤ ν_max``) exceeds ``tolerance``; otherwise Euler–Bernoulli, the
            cheaper basis. Without ``r²``, ``s²`` (below, or a Timoshenko ``model``) there is
            nothing to estimate and ``"auto"`` keeps Euler–Bernoulli.
        rotary_inertia: ``r²`` of the real beam, in ``[0, 1]``
            (:meth:`Actuator.beam_parameters`); default the model's own when it is a
            Timoshenko model.
        shear_flexibility: ``s²`` of the real beam, in ``[0, 1]``; default as for
            ``rotary_inertia``.
        verify: compare the chosen model with ``(2N, 2M)`` (compiles two models).

    Returns:
        A :class:`Plan`.

    Example:
        >>> import numpy as np, efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11)
        >>> p = efn_jax.plan(model, efn_jax.Step(1.0), np.linspace(0, 20, 41), tolerance=1e-3)
        >>> p.estimated_error <= 1e-3
        True
    """
    if not isinstance(model, Model):
        raise TypeError(f"model must be an efn_jax.Model, got {type(model).__name__}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be finite and > 0, got {tolerance!r}")
    if inlet is not None and not isinstance(inlet, Inlet):
        raise TypeError(f"inlet must be an efn_jax inlet (Step, Sine, ...), got {inlet!r}")
    request = beam_request(beam)
    if method is not None and method not in METHODS:
        raise ValueError(
            f"method must be one of {METHODS}, got {method!r}{suggest(method, METHODS)}"
        )
    for name, value, high in (
        ("n_modes", n_modes, MAX_MODES),
        ("n_pressure_modes", n_pressure_modes, MAX_PRESSURE_MODES),
    ):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise TypeError(f"{name} must be an integer or None, got {value!r}")
        if not 1 <= int(value) <= high:
            raise ValueError(f"{name} must be in [1, {high}], got {int(value)}")
    reference = reference_beam(model, rotary_inertia, shear_flexibility)
    check_request(request, reference)
    X = np.atleast_1d(np.asarray(X, float))
    if X.ndim != 1 or X.size == 0 or not np.all((X >= 0) & (X <= 1)):
        raise ValueError(f"X must be points in [0, 1], got {X.tolist()!r}")
    Xe = X if X.size <= 5 else X[np.unique(np.linspace(0, X.size - 1, 5).astype(int))]
    frequency = nu is not None
    if not frequency:
        if T is None:
            T = np.linspace(0.0, 20.0, 201)
        if inlet is None:
            inlet = Step(1.0)  # type: ignore[arg-type]
        T = np.atleast_1d(np.asarray(T, float))
        if T.ndim != 1 or T.size == 0 or not np.all(np.isfinite(T)) or np.any(np.diff(T) < 0):
            raise ValueError("T must be a non-empty, finite, non-decreasing 1-D grid")
    else:
        nu = np.atleast_1d(np.asarray(nu, float))
        if nu.ndim != 1 or nu.size == 0 or not np.all(np.isfinite(nu)):
            raise ValueError("nu must be a non-empty, finite 1-D grid")
    tau, zeta, K = float(model.tau), float(model.zeta), float(model.gain)
    data = _modal_data(model.layout, float(model.length_ratio), Xe)
    omega, beta, j, h, psi, d = data.omega, data.beta, data.j, data.h, data.psi, data.d
    lam = beta**2 / tau
    c = 2.0 / beta
    alpha1 = math.sqrt(omega[0])
    pole = -zeta + 1j * np.sqrt(omega**2 - zeta**2)
    weights = np.max(np.abs(psi), axis=0)  # (N,)
    window = slice(M_C // 2, M_C, 8)  # the envelope |e_m| β_m is flat: 32 modes suffice

    if frequency:
        chosen_method = "frf"
        nu_eval = _evaluation_subset(nu)
        nu_max = float(np.max(nu))
        n_eval = nu.size
        b = (lam * c)[None, :] / (lam[None, :] + 1j * nu_eval[:, None])  # (F, M)
        q = K * (h[None, :] + b @ j.T)  # (F, N)
        s = 1j * nu_eval[:, None]
        R = (s**2 + 2 * zeta * s) / (s**2 + 2 * zeta * s + omega[None, :] ** 2)  # (F, N)
        A_hat = np.max(np.abs(q * R), axis=0)
        B = b - c[None, :]  # (F, M): B_m(ν)
        u_max = 1.0
        # beam tail
        contrib = weights * A_hat
        e_N = np.concatenate([np.cumsum(contrib[::-1])[::-1][1:], [0.0]])
        # pressure tail
        e_M_exact = _pressure_tail(K, B, d, psi, K * j, filt=R)
        env = np.zeros(N_MAX)
        for start in range(0, nu_eval.size, 64):
            Rc = R[start : start + 64]
            share = np.cumsum(
                j[None, None, :, window] * Rc[:, None, :, None] * psi[None, :, :, None], axis=2
            )
            e_m = d[None, :, None, window] - share  # (f, P, N, W)
            env = np.maximum(env, np.max(np.abs(e_m) * beta[window], axis=(0, 1, 3)))
    else:
        terms = _exponential_terms(inlet)
        if method is None:
            chosen_method = "closed" if terms is not None else "lti"
        else:
            chosen_method = method
        T_eval = _evaluation_subset(T)
        grid = _fine_grid(inlet, T_eval)
        u, jumps = _inlet_pieces(inlet, terms, grid)
        assert inlet is not None  # set to Step(1.0) above when not given
        u_max = max(float(np.max(np.abs(u))), abs(float(inlet.initial_level)), 1e-300)
        slopes = np.abs(np.diff(u)) / np.maximum(np.diff(grid), 1e-300) if grid.size > 1 else [0]
        slope_max = float(np.max(slopes)) if len(slopes) else 0.0
        jumps_abs = sum(abs(v) for v in jumps.values())
        nu_c = float(inlet.frequency) if isinstance(inlet, Sine) else 0.0
        if isinstance(inlet, SmoothedStep | SmoothedRelease):
            nu_c = 1.0 / float(inlet.delta)
        elif isinstance(inlet, Bump):
            nu_c = 8.0 / float(inlet.width)
        positive = T[T > 0]
        first = float(positive[0]) if positive.size else 0.0
        nu_max = max(nu_c, (np.pi / first) if jumps_abs > 0 and first > 0 else 0.0)
        if nu_max == 0.0 and slope_max > 0:
            nu_max = slope_max / u_max
        n_eval = T.size
        # Pressure coordinates B_m(T) (exact, M_C modes), ringing phasors ρ_n(T).
        forced = None
        if terms is not None and not isinstance(inlet, Samples):
            B_time = np.real(_closed_drive(lam, terms, jumps[0.0], T_eval)) * (-c)[None, :]
            rho = _closed_drive(-pole, terms, jumps[0.0], T_eval)
            # B_m = homogeneous transient e^{−λ_m T} + parts that follow the inlet e^{σT}
            hom, sig, parts = _drive_parts(lam, terms, jumps[0.0])
            B_share = np.where(
                T_eval[:, None] > 0, np.real(hom) * np.exp(-np.outer(T_eval, lam)), 0
            )
            B_share = B_share * (-c)[None, :]
            if sig.size:
                wave = np.where(T_eval[:, None] > 0, np.exp(np.outer(T_eval, sig)), 0)  # (n_T, S)
                s_ = sig[:, None]
                R_sig = (s_**2 + 2 * zeta * s_) / (s_**2 + 2 * zeta * s_ + omega[None, :] ** 2)
                forced = (wave, R_sig, parts * (-c)[None, :], K * j)  # parts: (S, M) of B_m
        else:
            B_time = np.real(_propagate(lam, grid, u, jumps, T_eval)) * (-c)[None, :]
            rho = _propagate(-pole, grid, u, jumps, T_eval)
            B_share = B_time
        # ringing phasor amplitude q̂_n: pressure filter at resonance (the residual h_n, modes
        # beyond M_C, relaxes at about λ_{M_C}) or at the inlet's own frequency if larger
        lam_top = lam[-1]

        def excitation(s_):  # (N,) complex, s_ broadcast against (N, 1)
            filt = (lam * c)[None, :] / (lam[None, :] + s_)
            return K * (h * lam_top / (lam_top + s_[:, 0]) + np.einsum("nm,nm->n", j, filt))

        s_res = 1j * omega[:, None]
        s_inl = 1j * nu_c + 0 * omega[:, None]
        q_res, q_nu = excitation(s_res), excitation(s_inl)
        use_inlet = (nu_c > 0) & (np.abs(q_nu) > np.abs(q_res))
        q_hat = np.where(use_inlet, q_nu, q_res)
        s_hat = np.where(use_inlet[:, None], s_inl, s_res)
        Rlam = (lam[None, :] ** 2 - 2 * zeta * lam[None, :]) / (
            lam[None, :] ** 2 - 2 * zeta * lam[None, :] + omega[:, None] ** 2
        )  # (N, M) = R_n(−λ_m)
        # signed modal amplitudes A_n(T) ≈ Re[q̂_n ρ_n(T)] + Σ_m K j_nm R_n(−λ_m) B_m(T)
        A_time = np.real(q_hat[None, :] * rho) + B_share @ (K * j * Rlam).T  # (n_T, N)
        if forced is not None:
            wave, R_sig, parts, Kj = forced
            A_time = A_time + np.real(wave @ (R_sig * (parts @ Kj.T)))
        # ringing of retained modes from the pressure modes the truncation equilibrates:
        # Δq̂_n = −K Σ_{m>M} j_nm c_m s/(λ_m + s) at the same s
        dq = -K * j * c[None, :] * s_hat / (lam[None, :] + s_hat)  # (N, M)
        tail_q = _reverse_cumsum(dq)  # (N, M_C + 1): Σ_{m>M}
        # beam tail
        modal = psi[None, :, :] * A_time[:, None, :]  # (n_T, P, N)
        rev_n = np.cumsum(modal[..., ::-1], axis=-1)[..., ::-1]  # Σ_{n ≥ N'}
        e_N = np.concatenate([np.max(np.abs(rev_n[..., 1:]), axis=(0, 1)), [0.0]])
        contrib = weights * np.max(np.abs(A_time), axis=0)
        # pressure tail
        e_M_exact = _pressure_tail(
            K, B_time, d, psi, K * j * Rlam, ring=(rho, tail_q), B_share=B_share, forced=forced
        )
        e_m = d[:, None, window] - np.cumsum(
            (j * Rlam)[None, :, window] * psi[:, :, None], axis=1
        )  # (P, N, W)
        env = np.max(np.abs(e_m) * beta[window], axis=(0, 2))
    e_N = e_N + contrib[-1] * N_MAX / 2.0  # power-law continuation beyond N_MAX

    # continuation beyond M_C: |e_m| ≈ E/β_m, |B_m| from jumps and slope. The terms decrease
    # with m, so a left-endpoint sum over geometric bins of modes bounds Σ_{m>M} from above.
    starts = np.unique(np.geomspace(M_C + 1, M_HI + 1, 481).round().astype(int))  # bin edges
    bt = np.pi * (starts[:-1] - 0.5)
    lam_t = bt**2 / tau
    if frequency:
        mag = (2 / bt) * nu_max / np.sqrt(lam_t**2 + nu_max**2)
    else:
        mag = (2 / bt) * (jumps_abs * np.exp(-np.minimum(lam_t * first, 700.0)) + slope_max / lam_t)
    far = np.abs(K) * mag / bt * np.diff(starts)  # times env_N
    far_tail = np.concatenate([np.cumsum(far[::-1])[::-1], [0.0]])  # Σ_{m ≥ starts[k]}
    e_M_exact = e_M_exact + far_tail[0] * env[:, None]
    pick = np.arange(4, starts.size, 4)
    M_far = starts[pick] - 1
    e_M_far = far_tail[pick][None, :] * env[:, None]  # (N, len)
    M_grid = np.concatenate([M_CANDIDATES, M_far])
    scale = max(abs(K) * data.i2_max * u_max, 1e-300)
    e_M = np.concatenate([e_M_exact, e_M_far], axis=1) / scale  # (N, len(M_grid))
    e_N = e_N / scale

    chosen_regime = regime or _regime(tau, nu_max, alpha1)
    if chosen_regime not in REGIMES:
        raise ValueError(f"regime must be one of {REGIMES}, got {regime!r}")
    P = X.size
    N_grid = np.arange(1, N_MAX + 1)
    total = e_N[:, None] + e_M
    cost = cost_model(N_grid[:, None], M_grid[None, :], max(n_eval, 1), P)
    ok = total <= MARGIN * tolerance
    # A given count is estimated by the largest examined count that does not exceed it: the
    # error does not grow with the count, so the estimate stays an upper estimate.
    if n_modes is not None:
        ok &= (N_grid == min(int(n_modes), N_MAX))[:, None]
    if n_pressure_modes is not None:
        below = M_grid[M_grid <= int(n_pressure_modes)]
        ok &= (M_grid == (below[-1] if below.size else M_grid[0]))[None, :]
    if np.any(ok):
        masked = np.where(ok, cost, np.inf)
        i, k = np.unravel_index(np.argmin(masked), masked.shape)
        note = ""
    else:
        fixed = np.ones_like(ok)
        if n_modes is not None:
            fixed &= (N_grid == min(int(n_modes), N_MAX))[:, None]
        if n_pressure_modes is not None:
            below = M_grid[M_grid <= int(n_pressure_modes)]
            fixed &= (M_grid == (below[-1] if below.size else M_grid[0]))[None, :]
        i, k = np.unravel_index(np.argmin(np.where(fixed, total, np.inf)), total.shape)
        note = " (target not reached within the examined or given counts; most accurate shown)"
    N, M = int(N_grid[i]), int(M_grid[k])
    if n_modes is not None:
        N = int(n_modes)
    if n_pressure_modes is not None:
        M = int(n_pressure_modes)
    est = float(total[i, k])
    horizon = math.inf if frequency else float(T[-1])
    beam_fields = choose_beam(
        request, reference, data, N, K, zeta, horizon, nu_max, frequency, tolerance
    )
    options = {}
    if chosen_method == "lti" and isinstance(inlet, Bump):
        options["max_step"] = float(inlet.width) / 64.0
    reason = (
        f"τ={tau:.3g}, ζ={zeta:.3g}; frequency content ν_max≈{nu_max:.3g} (τ·ν_max="
        f"{tau * nu_max:.3g}, τ·α₁²={tau * alpha1**2:.3g}) → {chosen_regime}. "
        f"Beam tail beyond N={N}: {e_N[i]:.2e}; pressure tail beyond M={M}: {e_M[i, k]:.2e} "
        f"(relative to S₀={scale:.3g}); target {tolerance:.1e}{note}. "
        f"Cost model {float(cost_model(N, M, max(n_eval, 1), P)):.3g} flops."
    )
    result = Plan(
        method=method or chosen_method,
        regime=chosen_regime,
        n_modes=N,
        n_pressure_modes=M,
        estimated_error=est,
        reason=reason,
        options=options,
        cost=float(cost_model(N, M, max(n_eval, 1), P)),
        n_panels=panels_for(M),
        beam_tail=float(e_N[i]),
        pressure_tail=float(e_M[i, k]),
        scale=scale,
        **beam_fields,
    )
    if verify:
        result = _verify(result, model, inlet, T, nu, X, scale)
    return result


def _verify(result, model, inlet, T, nu, X, scale):
    from .._solvers._frf import frf
    from .._solvers._response import response

    small = result.apply(model)
    big = dataclasses.replace(
        result,
        n_modes=2 * result.n_modes,
        n_pressure_modes=2 * result.n_pressure_modes,
        n_panels=panels_for(2 * result.n_pressure_modes),
    ).apply(model)
    if nu is not None:
        a, b = frf(small, nu, X).deflection, frf(big, nu, X).deflection
    else:
        a = response(small, inlet, T, X, method=result.method, **result.options).deflection
        b = response(big, inlet, T, X, method=result.method, **result.options).deflection
    err = float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) / scale
    return dataclasses.replace(result, verified_error=err)
