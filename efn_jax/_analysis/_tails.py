"""The planner's error model: the truncation tails of a scene, in numpy (no JAX).

Relative to the scene's static scale ``S₀ = |K| max_X |I₂[Φ](X)| · max |P_in|`` (for an FRF,
per unit inlet amplitude), for every beam-mode count ``N ≤ N_MAX`` and every candidate
pressure-mode count M (:data:`M_CANDIDATES` up to ``M_C``, then geometric bins up to ``M_HI``):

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
an even spread of the rest (:func:`efn_jax._analysis._drives.evaluation_subset`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .._core._inlets import Bump, Samples, Sine, SmoothedRelease, SmoothedStep
from ._drives import (
    closed_drive,
    drive_parts,
    evaluation_subset,
    fine_grid,
    inlet_pieces,
    propagate,
)
from ._modal_data import M_C, N_MAX, Modal

__all__ = ["M_CANDIDATES", "M_HI", "Tails", "scene_tails"]

M_HI = 400_000  # largest M considered
# Candidate pressure-mode counts within the exactly computed ones: every M up to 64, then
# steps of ~6 %, finer than the factor 2 of cost the plan is allowed to lose.
M_CANDIDATES = np.unique(
    np.concatenate([np.arange(1, 65), np.geomspace(64, M_C, 36).round().astype(int)])
)


class Tails(NamedTuple):
    """The truncation tails of a scene, relative to its static scale.

    Attributes:
        beam: ``e_N`` for ``N = 1 … N_MAX``, shape ``(N_MAX,)``.
        pressure: ``e_M`` for each N and each M of ``M_grid``, ``(N_MAX, len(M_grid))``.
        M_grid: the candidate pressure-mode counts.
        scale: the static scale ``S₀`` (units of D).
        nu_max: the scene's highest frequency (the inlet's content, or the band's top).
        n_eval: the number of output times (or frequencies) the cost model counts.
    """

    beam: np.ndarray
    pressure: np.ndarray
    M_grid: np.ndarray
    scale: float
    nu_max: float
    n_eval: int


class _Raw(NamedTuple):
    """A branch's tails before the continuation beyond ``M_C`` and the scaling."""

    beam: np.ndarray  # e_N (N_MAX,), the last mode's contribution not yet continued
    last: float  # the last examined mode's contribution (for the power law beyond N_MAX)
    pressure: np.ndarray  # (N_MAX, len(M_CANDIDATES))
    envelope: np.ndarray  # max |e_m| β_m over the window of modes, per N: (N_MAX,)
    magnitude: Callable  # |B_m| beyond M_C from (β_m, λ_m)
    u_max: float
    nu_max: float
    n_eval: int


def _common(data: Modal, tau: float, zeta: float):
    """``(λ_m, c_m, beam poles, max_X |Ψ_n|)`` and the window of modes of the envelope."""
    lam = data.beta**2 / tau
    c = 2.0 / data.beta
    pole = -zeta + 1j * np.sqrt(data.omega**2 - zeta**2)
    weights = np.max(np.abs(data.psi), axis=0)  # (N,)
    window = slice(M_C // 2, M_C, 8)  # the envelope |e_m| β_m is flat: 32 modes suffice
    return lam, c, pole, weights, window


def frequency_tails(data: Modal, tau: float, zeta: float, K: float, nu) -> _Raw:
    """The tails of an FRF on the frequencies ``nu`` (module docstring)."""
    omega, beta, j, h, psi, d = data.omega, data.beta, data.j, data.h, data.psi, data.d
    lam, c, _, weights, window = _common(data, tau, zeta)
    nu_eval = evaluation_subset(nu)
    nu_max = float(np.max(nu))
    b = (lam * c)[None, :] / (lam[None, :] + 1j * nu_eval[:, None])  # (F, M)
    q = K * (h[None, :] + b @ j.T)  # (F, N)
    s = 1j * nu_eval[:, None]
    R = (s**2 + 2 * zeta * s) / (s**2 + 2 * zeta * s + omega[None, :] ** 2)  # (F, N)
    A_hat = np.max(np.abs(q * R), axis=0)
    B = b - c[None, :]  # (F, M): B_m(ν)
    # beam tail
    contrib = weights * A_hat
    e_N = np.concatenate([np.cumsum(contrib[::-1])[::-1][1:], [0.0]])
    # pressure tail
    e_M_exact = pressure_tail(K, B, d, psi, K * j, filt=R)
    env = np.zeros(N_MAX)
    for start in range(0, nu_eval.size, 64):
        Rc = R[start : start + 64]
        share = np.cumsum(
            j[None, None, :, window] * Rc[:, None, :, None] * psi[None, :, :, None], axis=2
        )
        e_m = d[None, :, None, window] - share  # (f, P, N, W)
        env = np.maximum(env, np.max(np.abs(e_m) * beta[window], axis=(0, 1, 3)))
    return _Raw(
        e_N,
        contrib[-1],
        e_M_exact,
        env,
        lambda bt, lam_t: (2 / bt) * nu_max / np.sqrt(lam_t**2 + nu_max**2),
        1.0,
        nu_max,
        nu.size,
    )


def inlet_content(inlet, T, grid, u, jumps):
    """``(u_max, slope_max, Σ|jumps|, ν_c, first positive time, ν_max)`` of a time scene.

    ``ν_c`` is the inlet's own frequency (a sine's, ``1/δ`` of a smoothed step, ``8/width`` of
    a bump); ``ν_max`` the larger of it and ``π/T_1`` after a jump (the first output time
    resolves at most that), else the inlet's relative slope.
    """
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
    return u_max, slope_max, jumps_abs, nu_c, first, nu_max


def _pressure_drives(data, lam, c, pole, zeta, K, inlet, terms, T_eval, grid, u, jumps):
    """``(B_m(T), ρ_n(T), the part of B that the beam's share applies to, the parts that
    follow the inlet or None)``: exact, ``M_C`` modes, at the evaluation times."""
    forced = None
    if terms is not None and not isinstance(inlet, Samples):
        B_time = np.real(closed_drive(lam, terms, jumps[0.0], T_eval)) * (-c)[None, :]
        rho = closed_drive(-pole, terms, jumps[0.0], T_eval)
        # B_m = homogeneous transient e^{−λ_m T} + parts that follow the inlet e^{σT}
        hom, sig, parts = drive_parts(lam, terms, jumps[0.0])
        B_share = np.where(T_eval[:, None] > 0, np.real(hom) * np.exp(-np.outer(T_eval, lam)), 0)
        B_share = B_share * (-c)[None, :]
        if sig.size:
            wave = np.where(T_eval[:, None] > 0, np.exp(np.outer(T_eval, sig)), 0)  # (n_T, S)
            s_ = sig[:, None]
            R_sig = (s_**2 + 2 * zeta * s_) / (s_**2 + 2 * zeta * s_ + data.omega[None, :] ** 2)
            forced = (wave, R_sig, parts * (-c)[None, :], K * data.j)  # parts: (S, M) of B_m
    else:
        B_time = np.real(propagate(lam, grid, u, jumps, T_eval)) * (-c)[None, :]
        rho = propagate(-pole, grid, u, jumps, T_eval)
        B_share = B_time
    return B_time, rho, B_share, forced


def _ringing(data, lam, c, K, nu_c):
    """``(q̂_n, s_n)``: the ringing phasor amplitude and the rate it is evaluated at.

    The pressure filter at resonance (the residual ``h_n``, modes beyond ``M_C``, relaxes at
    about ``λ_{M_C}``) or at the inlet's own frequency if larger.
    """
    omega, j, h = data.omega, data.j, data.h
    lam_top = lam[-1]

    def excitation(s_):  # (N,) complex, s_ broadcast against (N, 1)
        filt = (lam * c)[None, :] / (lam[None, :] + s_)
        return K * (h * lam_top / (lam_top + s_[:, 0]) + np.einsum("nm,nm->n", j, filt))

    s_res = 1j * omega[:, None]
    s_inl = 1j * nu_c + 0 * omega[:, None]
    q_res, q_nu = excitation(s_res), excitation(s_inl)
    use_inlet = (nu_c > 0) & (np.abs(q_nu) > np.abs(q_res))
    return np.where(use_inlet, q_nu, q_res), np.where(use_inlet[:, None], s_inl, s_res)


def time_tails(data: Modal, tau: float, zeta: float, K: float, inlet, terms, T) -> _Raw:
    """The tails of a time response to ``inlet`` at the times ``T`` (module docstring).

    ``terms``: the inlet's exponential terms (:func:`efn_jax._analysis._drives.exponential_terms`)
    or ``None``.
    """
    omega, beta, j, psi, d = data.omega, data.beta, data.j, data.psi, data.d
    lam, c, pole, weights, window = _common(data, tau, zeta)
    T_eval = evaluation_subset(T)
    grid = fine_grid(inlet, T_eval)
    u, jumps = inlet_pieces(inlet, terms, grid)
    u_max, slope_max, jumps_abs, nu_c, first, nu_max = inlet_content(inlet, T, grid, u, jumps)
    B_time, rho, B_share, forced = _pressure_drives(
        data, lam, c, pole, zeta, K, inlet, terms, T_eval, grid, u, jumps
    )
    q_hat, s_hat = _ringing(data, lam, c, K, nu_c)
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
    tail_q = reverse_cumsum(dq)  # (N, M_C + 1): Σ_{m>M}
    # beam tail
    modal = psi[None, :, :] * A_time[:, None, :]  # (n_T, P, N)
    rev_n = np.cumsum(modal[..., ::-1], axis=-1)[..., ::-1]  # Σ_{n ≥ N'}
    e_N = np.concatenate([np.max(np.abs(rev_n[..., 1:]), axis=(0, 1)), [0.0]])
    contrib = weights * np.max(np.abs(A_time), axis=0)
    # pressure tail
    e_M_exact = pressure_tail(
        K, B_time, d, psi, K * j * Rlam, ring=(rho, tail_q), B_share=B_share, forced=forced
    )
    e_m = d[:, None, window] - np.cumsum(
        (j * Rlam)[None, :, window] * psi[:, :, None], axis=1
    )  # (P, N, W)
    env = np.max(np.abs(e_m) * beta[window], axis=(0, 2))

    def magnitude(bt, lam_t):
        return (2 / bt) * (
            jumps_abs * np.exp(-np.minimum(lam_t * first, 700.0)) + slope_max / lam_t
        )

    return _Raw(e_N, contrib[-1], e_M_exact, env, magnitude, u_max, nu_max, T.size)


def scene_tails(data: Modal, tau: float, zeta: float, K: float, inlet, terms, T, nu) -> Tails:
    """The tails of the scene (an FRF when ``nu`` is given), continued and scaled.

    Beyond ``M_C``: ``|e_m| ≈ E/β_m`` and ``|B_m|`` from the jumps and the slope (or the band).
    The terms decrease with m, so a left-endpoint sum over geometric bins of modes bounds
    ``Σ_{m>M}`` from above. Beyond ``N_MAX`` the beam tail is continued as a power law.
    """
    raw = (
        frequency_tails(data, tau, zeta, K, nu)
        if nu is not None
        else time_tails(data, tau, zeta, K, inlet, terms, T)
    )
    e_N = raw.beam + raw.last * N_MAX / 2.0  # power-law continuation beyond N_MAX
    starts = np.unique(np.geomspace(M_C + 1, M_HI + 1, 481).round().astype(int))  # bin edges
    bt = np.pi * (starts[:-1] - 0.5)
    lam_t = bt**2 / tau
    far = np.abs(K) * raw.magnitude(bt, lam_t) / bt * np.diff(starts)  # times env_N
    far_tail = np.concatenate([np.cumsum(far[::-1])[::-1], [0.0]])  # Σ_{m ≥ starts[k]}
    e_M_exact = raw.pressure + far_tail[0] * raw.envelope[:, None]
    pick = np.arange(4, starts.size, 4)
    M_far = starts[pick] - 1
    e_M_far = far_tail[pick][None, :] * raw.envelope[:, None]  # (N, len)
    scale = max(abs(K) * data.i2_max * raw.u_max, 1e-300)
    return Tails(
        beam=e_N / scale,
        pressure=np.concatenate([e_M_exact, e_M_far], axis=1) / scale,
        M_grid=np.concatenate([M_CANDIDATES, M_far]),
        scale=scale,
        nu_max=raw.nu_max,
        n_eval=raw.n_eval,
    )


def reverse_cumsum(a):
    """``Σ_{m ≥ k}`` along the last axis for k = 0..M (the last entry 0): ``(..., M + 1)``."""
    rev = np.cumsum(a[..., ::-1], axis=-1)[..., ::-1]
    return np.concatenate([rev, np.zeros(rev.shape[:-1] + (1,), rev.dtype)], axis=-1)


def pressure_tail(K, B, d, psi, coupling, filt=None, ring=None, B_share=None, forced=None):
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
        G = tails_at_candidates(parts, Kj)  # Σ_{m ≥ M} K j_nm parts_σm: (S, N, Mc)
    for start in range(0, n, block):
        sl = slice(start, start + block)
        direct = tails_at_candidates(B[sl], K * d)  # (b, P, Mc)
        share = tails_at_candidates(B_share[sl], coupling)  # (b, N, Mc)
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


def tails_at_candidates(B, rows):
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
