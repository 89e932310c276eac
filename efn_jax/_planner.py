"""Model selection: the cheapest model that meets a scene's accuracy target (docs/physics.md).

``plan(model, inlet, T | nu, X, tolerance)`` picks a method, names the regime, and chooses the
numbers of beam modes N and pressure modes M from a-priori estimates of the truncation error,
all relative to the scene's static scale ``S₀ = |K| max_X |I₂[Φ](X)| · max |P_in|`` (for an
FRF, per unit inlet amplitude). The estimates use the exact modal structure of the model
(:mod:`efn_jax._model`), with pressure coordinates ``B_m = b_m − c_m P_in`` that obey
``B_m' = −λ_m B_m − c_m P_in'`` whatever M is:

* **beam tail** — dropping modes ``n > N`` drops their dynamic amplitude ``A_n = a_n + q_n``:
  ``e_N = Σ_{n>N} |Ψ_n(X)| Â_n``. For a time response ``Â_n = |q̂_n| max_T |ρ_n(T)| +
  max_T |Σ_m K j_nm R_n(−λ_m) B_m(T)|``, where ``ρ_n(T) = ∫₀^T e^{p_n(T−s)} dP_in(s)`` is the
  ringing phasor of mode n (pole ``p_n = −ζ + iω_d``) driven by the inlet's changes,
  ``q̂_n = max(|q_n(ω_n)|, |q_n(ν_c)|)`` the modal excitation at resonance and at the inlet's
  own frequency, and the second term the transient of the pressure poles filtered by the
  acceleration-input factor ``R_n(s) = (s² + 2ζs)/(s² + 2ζs + ω_n²)``. For an FRF
  ``Â_n = max_ν |q_n(ν) R_n(iν)|``.
* **pressure tail** — the truncated model holds pressure modes ``m > M`` in equilibrium
  (``B_m ≡ 0``); the neglected part is ``K Σ_{m>M} B_m e_m(X)`` with
  ``e_m = d_m − Σ_{n≤N} j_nm R_n Ψ_n(X)``: the pressure mode's quasi-static deflection less
  what the retained beam modes absorb. After a step this is the initial layer of duration
  ``τ/β_M²`` with its Gibbs error ``~0.2K/M``, so an early first output time and a large τ
  demand many modes. Beyond the ``M_c`` computed modes, ``|e_m| ∝ 1/β_m`` and
  ``B_m`` is extrapolated from the inlet's jumps and slope.

The cost model, used to compare configurations deterministically, is the flop count of the
modal solvers ``N·M·n_T + n_T·(N + M)·P`` (``n_T`` output times or frequencies, ``P`` points).
With ``verify=True`` the plan is checked a posteriori against ``(2N, 2M)``.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from ._inlets import Bump, Inlet, Release, Samples, Sine, SmoothedStep, Step
from ._model import Model, default_panels

__all__ = ["Plan", "plan"]

N_MAX = 48  # beam modes examined by the estimates
M_C = 512  # pressure modes computed exactly by the estimates (quadrature-resolved)
M_HI = 400_000  # largest M considered
REGIMES = ("inviscid", "coupled", "quasi-static")


@dataclasses.dataclass(frozen=True)
class Plan:
    """The planner's choice for a scene.

    Attributes:
        method: ``"closed"``, ``"lti"`` (time responses) or ``"frf"``.
        regime: ``"inviscid"``, ``"coupled"`` or ``"quasi-static"``.
        n_modes: beam modes N.
        n_pressure_modes: pressure modes M.
        estimated_error: a-priori estimate of ``max |D − D_∞|`` over the scene, relative to the
            static scale ``S₀``.
        reason: a human-readable account of the choice.
        options: method options (``lti``: ``max_step``).
        cost: the flop-count cost model of the choice.
        verified_error: with ``verify=True``, ``max |D(N, M) − D(2N, 2M)| / S₀``; else None.
        n_panels: quadrature panels that resolve ``sin(β_M X_f)``.
    """

    method: str
    regime: str
    n_modes: int
    n_pressure_modes: int
    estimated_error: float
    reason: str
    options: dict = dataclasses.field(default_factory=dict)
    cost: float = 0.0
    verified_error: float | None = None
    n_panels: int = 64

    def apply(self, model: Model) -> Model:
        """``model`` with this plan's N and M (its quadrature follows M by default)."""
        return model.with_truncation(self.n_modes, self.n_pressure_modes)

    def __str__(self):
        return (
            f"method={self.method} regime={self.regime} N={self.n_modes} "
            f"M={self.n_pressure_modes} estimated_error={self.estimated_error:.2e}\n{self.reason}"
        )


def panels_for(n_pressure_modes: int) -> int:
    """Panels whose 12-node Gauss rule resolves ``sin(β_M X_f)`` (the Model's own default)."""
    return default_panels(n_pressure_modes)


def cost_model(N, M, n_T, P=1):
    """Flop-count cost ``N·M·n_T + n_T·(N + M)·P`` of a modal solve (deterministic)."""
    return N * M * n_T + n_T * (N + M) * P


# -- inlet sampling ------------------------------------------------------------------------
def _fine_grid(inlet, T):
    """A grid on which the inlet is piecewise linear to plotting accuracy (union with T)."""
    end = float(T[-1]) if len(T) else 0.0
    pts = [np.asarray(T, float), [0.0, end]]
    if isinstance(inlet, Sine):
        nu = float(inlet.frequency)
        n = int(min(20000, max(16, 32 * nu * end / (2 * np.pi))))
        pts.append(np.linspace(0.0, end, n + 1))
    elif isinstance(inlet, SmoothedStep):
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


def _inlet_pieces(inlet, grid):
    """Values on the grid, the jump at T = 0 (and at a late first sample), slopes."""
    u = np.asarray(inlet(jnp.asarray(grid)), float)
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


def _propagate(rates, grid, u, jumps, T, scale_in):
    """Exact ``z' = −rate z + scale_in u'`` (u piecewise linear + jumps) sampled at T.

    rates: ``(K,)`` complex/real with Re ≥ 0 (z decays as e^{−rate t}). Returns ``(n_T, K)``.
    """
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
                decay = np.exp(-x)
                with np.errstate(divide="ignore", invalid="ignore"):
                    gain = np.where(
                        np.abs(x) < 1e-8, dt, -np.expm1(-x) / np.where(rates == 0, 1, rates)
                    )
                z = decay * z + scale_in * slope * gain
        if i in jump_at:
            z = z + scale_in * jump_at[i]
        while k < len(T) and t_index[k] == i:
            out[k] = z if T[k] > 0 else 0.0  # T = 0 is the rest state, before any jump
            k += 1
    return out


# -- the planner ---------------------------------------------------------------------------
def _regime(tau, nu_max, alpha1):
    if tau * nu_max < 1e-3:
        return "inviscid"
    if tau * alpha1**2 > 1e3:
        return "quasi-static"
    return "coupled"


def _data(model, X):
    probe = Model(
        tau=model.tau,
        zeta=model.zeta,
        gain=model.gain,
        layout=model.layout,
        length_ratio=model.length_ratio,
        n_modes=N_MAX,
        n_pressure_modes=M_C,
        n_panels=max(model.panels, panels_for(M_C)),
        order=model.order,
    )
    coupling = probe.coupling()
    psi, i2phi, d, _ = probe.output_operators(jnp.asarray(X))
    Xall = jnp.linspace(0.0, 1.0, 33)
    static = float(np.max(np.abs(np.asarray(probe.static_deflection(Xall)))))
    as_np = {k: np.asarray(getattr(coupling, k)) for k in ("omega", "lam", "c", "g", "j", "h")}
    return as_np, np.asarray(psi), np.asarray(d), static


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
    verify: bool = False,
) -> Plan:
    """Choose the cheapest (method, N, M) whose estimated error meets ``tolerance``.

    Args:
        model: the :class:`Model` (its τ, ζ, K, layout; its N and M are ignored).
        inlet: the inlet of a time response (default ``Step(1)`` when ``T`` is given).
        T: output times of a time response. Without ``T`` and ``nu`` the scene is a unit step
            observed on ``linspace(0, 20, 201)``.
        nu: frequencies of an FRF (takes precedence over ``T``).
        X: output points.
        tolerance: target for ``max |D − D_∞|`` relative to the static scale S₀.
        outputs: requested outputs (``"deflection"``, ``"tip"``, ``"pressure"``): only the
            deflection is estimated; ``"pressure"`` only asks for at least the same M.
        method, regime, n_modes, n_pressure_modes: overrides; the rest is chosen around them.
        verify: compare the chosen model with ``(2N, 2M)`` (compiles two models).

    Returns:
        A :class:`Plan`.
    """
    if not isinstance(model, Model):
        raise TypeError(f"model must be an efn_jax.Model, got {type(model).__name__}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be finite and > 0, got {tolerance!r}")
    X = np.atleast_1d(np.asarray(X, float))
    Xe = X if X.size <= 5 else X[np.unique(np.linspace(0, X.size - 1, 5).astype(int))]
    frequency = nu is not None
    if not frequency:
        if T is None:
            T = np.linspace(0.0, 20.0, 201)
        if inlet is None:
            inlet = Step(1.0)  # type: ignore[arg-type]
        T = np.atleast_1d(np.asarray(T, float))
    else:
        nu = np.atleast_1d(np.asarray(nu, float))
    tau, zeta, K = float(model.tau), float(model.zeta), float(model.gain)
    data, psi, d, static = _data(model, Xe)
    omega, lam, c, g, j, h = (data[k] for k in ("omega", "lam", "c", "g", "j", "h"))
    alpha1 = math.sqrt(omega[0])
    pole = -zeta + 1j * np.sqrt(omega**2 - zeta**2)

    if frequency:
        chosen_method = "frf"
        nu_max = float(np.max(nu))
        n_eval = nu.size
        b = (lam * c)[None, :] / (lam[None, :] + 1j * nu[:, None])  # (F, M)
        q = K * (h[None, :] + b @ j.T)  # (F, N)
        s = 1j * nu[:, None]
        R = (s**2 + 2 * zeta * s) / (s**2 + 2 * zeta * s + omega[None, :] ** 2)  # (F, N)
        A_hat = np.max(np.abs(q * R), axis=0)
        B = b - c[None, :]  # (F, M): B_m(ν)
        ring_M: float | np.ndarray = 0.0  # the FRF's e_m already carries R_n(iν)
        Rm = R  # factor per (eval, n), independent of m
        u_max = 1.0
        jumps_abs, slope_max = 0.0, nu_max
        first = 0.0
        B_time = None
    else:
        assert inlet is not None  # set above for a time response
        if method is None:
            if inlet.exponential_terms() is not None:
                chosen_method = "closed"
            else:
                chosen_method = "lti"
        else:
            chosen_method = method
        grid = _fine_grid(inlet, T)
        u, jumps = _inlet_pieces(inlet, grid)
        u_max = max(float(np.max(np.abs(u))), abs(float(inlet.initial_level)), 1e-300)
        slopes = np.abs(np.diff(u)) / np.maximum(np.diff(grid), 1e-300) if grid.size > 1 else [0]
        slope_max = float(np.max(slopes)) if len(slopes) else 0.0
        jumps_abs = sum(abs(v) for v in jumps.values())
        nu_c = float(inlet.frequency) if isinstance(inlet, Sine) else 0.0
        if isinstance(inlet, SmoothedStep):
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
        B_time = _propagate(lam, grid, u, jumps, T, 1.0) * (-c)[None, :]  # (n_T, M)
        rho = _propagate(-pole, grid, u, jumps, T, 1.0)  # (n_T, N)
        # the residual h_n (modes beyond M_C) relaxes at about λ_{M_C}, not instantly
        lam_top = lam[-1]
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
        A_time = np.real(q_hat[None, :] * rho) + B_time @ (K * j * Rlam).T  # (n_T, N)
        # ringing of retained modes from the pressure modes the truncation equilibrates:
        # Δq̂_n = −K Σ_{m>M} j_nm c_m s/(λ_m + s) at the same s
        dq = -K * j * c[None, :] * s_hat / (lam[None, :] + s_hat)  # (N, M)
        tail_q = np.concatenate(
            [np.cumsum(dq[:, ::-1], axis=1)[:, ::-1], np.zeros((N_MAX, 1))], axis=1
        )  # (N, M_C + 1): Σ_{m>M}
        ring_terms = np.real(tail_q[None, :, :] * rho[:, :, None])  # (n_T, N, M+1)
        ring_M = np.cumsum(psi[None, :, :, None] * ring_terms[:, None], axis=2)  # (n_T,P,N,M+1)
        B = B_time
        Rm = None

    scale = max(static * u_max, 1e-300)
    # -- beam tail e_N (N = 1..N_MAX), with a power-law continuation beyond N_MAX
    weights = np.max(np.abs(psi), axis=0)  # (N,)
    if frequency:
        contrib = weights * A_hat
        e_N = np.concatenate([np.cumsum(contrib[::-1])[::-1][1:], [0.0]])  # e_N[N-1]
    else:
        contrib = weights * np.max(np.abs(A_time), axis=0)
        modal = psi[None, :, :] * A_time[:, None, :]  # (n_T, P, N)
        rev_n = np.cumsum(modal[..., ::-1], axis=-1)[..., ::-1]  # Σ_{n ≥ N'}
        e_N = np.concatenate([np.max(np.abs(rev_n[..., 1:]), axis=(0, 1)), [0.0]])
    e_N = e_N + contrib[-1] * N_MAX / 2.0  # power-law continuation beyond N_MAX

    # -- pressure tail e_M(N) for M = 0..M_C (exact modes), each N
    if frequency:
        # e_m(X; N) per eval point: d_m − Σ_{n≤N} j_nm R_n(iν) Ψ_n(X)
        proj = np.einsum("nm,fn,pn->fpnm", j, Rm, psi)  # (F, P, N, M)
        e_m = d[None, :, None, :] - np.cumsum(proj, axis=2)  # (F, P, N, M)
        terms = K * B[:, None, None, :] * e_m
    else:
        proj = np.einsum("nm,nm,pn->pnm", j, Rlam, psi)  # (P, N, M)
        e_m = d[:, None, :] - np.cumsum(proj, axis=1)  # (P, N, M)
        terms = K * B[:, None, None, :] * e_m[None]  # (n_T, P, N, M)
    rev = np.cumsum(terms[..., ::-1], axis=-1)[..., ::-1]  # Σ_{m ≥ M'} , index M' (0-based)
    tails = np.concatenate([rev, np.zeros(rev.shape[:-1] + (1,))], axis=-1)  # Σ_{m>M}, M=0..M_C
    e_M_exact = np.max(np.abs(tails + ring_M), axis=(0, 1))  # (N, M_C + 1)
    # continuation beyond M_C: |e_m| ≈ E/β_m, |B_m| from jumps and slope
    beta = np.pi * (np.arange(1, M_HI + 1) - 0.5)
    window = slice(M_C // 2, M_C)
    env = np.max(np.abs(e_m[..., window]) * beta[window], axis=-1)  # (..., P, N)
    env = np.max(env.reshape(-1, N_MAX), axis=0)  # (N,)
    bt = beta[M_C:]
    lam_t = bt**2 / tau
    if frequency:
        mag = (2 / bt) * nu_max / np.sqrt(lam_t**2 + nu_max**2)
    else:
        mag = (2 / bt) * (jumps_abs * np.exp(-np.minimum(lam_t * first, 700.0)) + slope_max / lam_t)
    far = np.abs(K) * mag / bt  # times env_N
    far_tail = np.concatenate([np.cumsum(far[::-1])[::-1], [0.0]])  # Σ_{m ≥ M_C+1+k}, k=0..
    e_M_exact = e_M_exact + far_tail[0] * env[:, None]
    M_far = np.unique(np.geomspace(M_C + 1, M_HI, 120).astype(int))
    e_M_far = far_tail[M_far - M_C][None, :] * env[:, None]  # (N, len)
    M_grid = np.concatenate([np.arange(1, M_C + 1), M_far])
    e_M = np.concatenate([e_M_exact[:, 1:], e_M_far], axis=1) / scale  # (N, len(M_grid))
    e_N = e_N / scale

    chosen_regime = regime or _regime(tau, nu_max, alpha1)
    if chosen_regime not in REGIMES:
        raise ValueError(f"regime must be one of {REGIMES}, got {regime!r}")
    P = X.size
    N_grid = np.arange(1, N_MAX + 1)
    total = e_N[:, None] + e_M
    cost = cost_model(N_grid[:, None], M_grid[None, :], max(n_eval, 1), P)
    ok = total <= tolerance
    if n_modes is not None:
        ok &= (N_grid == min(n_modes, N_MAX))[:, None]
    if n_pressure_modes is not None:
        ok &= (M_grid == M_grid[np.argmin(np.abs(M_grid - n_pressure_modes))])[None, :]
    if np.any(ok):
        masked = np.where(ok, cost, np.inf)
        i, k = np.unravel_index(np.argmin(masked), masked.shape)
        note = ""
    else:
        i, k = np.unravel_index(np.argmin(total), total.shape)
        note = " (target not reachable within the examined counts; most accurate shown)"
    N, M = int(N_grid[i]), int(M_grid[k])
    if n_modes is not None:
        N = int(n_modes)
    if n_pressure_modes is not None:
        M = int(n_pressure_modes)
    est = float(total[i, k])
    options = {}
    if chosen_method == "lti" and isinstance(inlet, Bump):
        options["max_step"] = float(inlet.width) / 64.0
    reason = (
        f"τ={tau:.3g}, ζ={zeta:.3g}; frequency content ν_max≈{nu_max:.3g} (τ·ν_max="
        f"{tau * nu_max:.3g}, τ·α₁²={tau * alpha1**2:.3g}) → {chosen_regime}. "
        f"Beam tail beyond N={N}: {e_N[i]:.2e}; pressure tail beyond M={M}: {e_M[i, k]:.2e} "
        f"(relative to S₀={scale:.3g}); target {tolerance:.1e}{note}. "
        f"Cost model N·M·n + n·(N+M)·P = {float(cost[i, k]):.3g}."
    )
    result = Plan(
        method=method or chosen_method,
        regime=chosen_regime,
        n_modes=N,
        n_pressure_modes=M,
        estimated_error=est,
        reason=reason,
        options=options,
        cost=float(cost[i, k]),
        n_panels=panels_for(M),
    )
    if verify:
        result = _verify(result, model, inlet, T, nu, X, scale)
    return result


def _verify(result, model, inlet, T, nu, X, scale):
    from ._frf import frf
    from ._response import response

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
