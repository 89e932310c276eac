"""The model-selection planner (efn_jax._analysis._planner) against a brute-force sweep.

For each scene a converged reference (N = 40, M = 1024, quadrature resolving every pressure
mode) is computed once. A truncated model (N, M) is *exactly* the reference's coupling with
beam modes n > N and pressure modes m > M removed (j, g rows/columns zeroed, h = g − Σ_{m≤M} j c
recomputed, Ψ_n and d_m columns zeroed), so every configuration of the sweep is evaluated by
one jit-compiled function of fixed shapes (no recompilation), with the library's own
DiagonalSystem. The brute force: for each N of a grid, the smallest adequate M of a grid by
bisection (the error is non-increasing in M along the grid, checked at the ends).

Error: ``max_{T,X} |D − D_ref| / S₀``, ``S₀ = |K| max |I₂[Φ]| max|P_in|`` (the planner's scale).
Cost: the deterministic flop count ``N·M·n_T + n_T·(N + M)·P`` (``efn_jax._analysis._planner.cost_model``);
wall times are recorded once in ``RECORD`` (printed with ``-s``), not asserted.
"""

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej
from efn_jax._analysis._planner import cost_model, panels_for, plan
from efn_jax._core._model import Coupling
from efn_jax._core._system import DiagonalSystem, assemble_outputs
from efn_jax._solvers._lti import _hold_grid
from efn_jax._solvers._response import inlet_values

N_REF, M_REF = 40, 1024
N_GRID = [1, 2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 20, 24, 28, 32, 40]
M_GRID = [1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 768, 1024]
TOL = 1e-3
RECORD = []

T_SHORT = np.linspace(0.0, 20.0, 41)
T_LONG = np.linspace(0.0, 160.0, 41)  # τ ≥ 1e4: first output after the initial layer of M_REF
NU = np.linspace(0.0, 40.0, 41)
U = ej.Uniform(1.0)
SAMPLES = ej.Samples(np.linspace(0.0, 20.0, 81), np.sin(np.linspace(0.0, 20.0, 81) * 0.7) ** 2)

SCENES = [
    # (name, tau, zeta, layout, inlet, T or None, nu or None, tolerance)
    ("inviscid-step", 1e-6, 0.11, U, ej.Step(1.0), T_SHORT, None, TOL),
    ("air-step", 1e-4, 0.11, U, ej.Step(1.0), T_SHORT, None, TOL),
    ("water-step", 1e-2, 0.11, U, ej.Step(1.0), T_SHORT, None, TOL),
    ("coupled-step", 1.0, 0.11, U, ej.Step(1.0), T_SHORT, None, TOL),
    ("viscous-step", 100.0, 0.11, U, ej.Step(1.0), T_SHORT, None, TOL),
    ("quasistatic-step", 1e4, 0.3, U, ej.Step(1.0), T_LONG, None, TOL),
    ("extreme-step", 1e6, 0.3, U, ej.Step(1.0), T_LONG, None, TOL),
    ("smoothed-fast", 1e-2, 0.11, U, ej.SmoothedStep(1.0, 0.05), T_SHORT, None, TOL),
    ("smoothed-slow", 1.0, 0.11, U, ej.SmoothedStep(1.0, 2.0), T_SHORT, None, TOL),
    ("sine-low", 1e-2, 0.05, U, ej.Sine(1.0, 2.0), T_SHORT, None, TOL),
    ("sine-res2", 1.0, 0.05, U, ej.Sine(1.0, 22.03), T_SHORT, None, TOL),
    ("release", 1e-1, 0.11, U, ej.Release(1.0), T_SHORT, None, TOL),
    ("samples", 1e-2, 0.11, U, SAMPLES, T_SHORT, None, TOL),
    ("bump", 1e-3, 0.11, U, ej.Bump(1.0, 0.5), T_SHORT, None, TOL),
    ("iso2-step", 1e-2, 0.11, ej.ModeIsolating(2), ej.Step(1.0), T_SHORT, None, TOL),
    ("iso2-coupled", 1.0, 0.11, ej.ModeIsolating(2), ej.Step(1.0), T_SHORT, None, TOL),
    ("segments-step", 1e-1, 0.11, ej.Segments([1.0, -0.5, 1.0]), ej.Step(1.0), T_SHORT, None, TOL),
    (
        "cheb-sine",
        1e-1,
        0.11,
        ej.Chebyshev([1.0, 0.3, -0.2]),
        ej.Sine(1.0, 5.0),
        T_SHORT,
        None,
        TOL,
    ),
    ("frf-inviscid", 1e-6, 0.11, U, None, None, NU, TOL),
    ("frf-coupled", 1.0, 0.11, U, None, None, NU, TOL),
    ("frf-iso2", 1e-2, 0.11, ej.ModeIsolating(2), None, None, NU, TOL),
    ("frf-cheb", 10.0, 0.2, ej.Chebyshev([1.0, 0.3, -0.2]), None, None, NU, TOL),
    ("step-tight", 1e-2, 0.11, U, ej.Step(1.0), T_SHORT, None, 3e-4),
    ("frf-segments", 1e-1, 0.05, ej.Segments([1.0, -0.5, 1.0]), None, None, NU, TOL),
]


class _Frozen(eqx.Module):
    """Just what DiagonalSystem.from_model reads: coupling(), gain, zeta."""

    cp: Coupling
    gain: jnp.ndarray
    zeta: jnp.ndarray

    def coupling(self):
        return self.cp


def _masked(cp, ops, nmask, mmask):
    j = cp.j * nmask[:, None] * mmask[None, :]
    g = cp.g * nmask
    c = Coupling(omega=cp.omega, lam=cp.lam, c=cp.c, g=g, j=j, h=g - j @ cp.c)
    psi, i2phi, d, sines = ops
    return c, (psi * nmask[None, :], i2phi, d * mmask[None, :], sines)


@eqx.filter_jit
def _time_tip(cp, gain, zeta, ops, nmask, mmask, inlet, T, grid, keep):
    c, ops = _masked(cp, ops, nmask, mmask)
    system = DiagonalSystem.from_model(_Frozen(c, gain, zeta))
    if grid is None:
        a, b = system.closed(inlet.exponential_terms(), inlet.initial_level, T)
    else:
        left = jnp.concatenate([grid[1:] == grid[:-1], jnp.zeros(1, bool)])
        u_grid = jnp.where(left, jnp.where(grid == 0, inlet.initial_level, 0.0), inlet(grid))
        a, b = system.hold(grid, u_grid)
        a, b = a[keep], b[keep]
    return assemble_outputs(system, ops, a, b, inlet_values(inlet, T))[0]


@eqx.filter_jit
def _frf_tip(cp, gain, zeta, ops, nmask, mmask, nu):
    c, (psi, i2phi, d, _) = _masked(cp, ops, nmask, mmask)
    omega2 = c.omega**2
    b = (c.lam * c.c)[None, :] / (c.lam[None, :] + 1j * nu[:, None])
    q = gain * (c.h[None, :] + b @ c.j.T)
    qs = -gain * ((i2phi - d @ c.c)[None, :] + b @ d.T)
    iv = 1j * nu[:, None]
    res = (2 * zeta * iv - nu[:, None] ** 2) / (omega2[None, :] - nu[:, None] ** 2 + 2 * zeta * iv)
    return (q * res) @ psi.T + qs


#: The reference coupling and tip operators per layout, computed at τ = 1. Only the pressure
#: rates λ_m = β_m²/τ depend on τ (``Model.coupling``): j, g, h, c, Ψ and d are functions of
#: the layout, so the 24 scenes need one quadrature per distinct layout, not one each.
_REFERENCE_OPERATORS: dict = {}


@eqx.filter_jit
def _coupling_and_tip_operators(model, X):
    # The library's Model.coupling_and_outputs (coupling() and output_operators(X) from one
    # pass over the pressure modes), compiled once per layout rather than run op by op: the
    # eager path compiled each of its primitives afresh for every layout and size. The same
    # operations, so the same values (checked at N = 40, M = 1024: equal to 4e-16 absolute).
    return model.coupling_and_outputs(X)


def _reference_operators(layout, tau):
    leaves = jax.tree_util.tree_leaves(layout)
    key = (type(layout).__name__, tuple(tuple(np.ravel(np.asarray(v)).tolist()) for v in leaves))
    if key not in _REFERENCE_OPERATORS:
        model = ej.Model(
            tau=1.0,
            zeta=0.11,
            layout=layout,
            n_modes=N_REF,
            n_pressure_modes=M_REF,
            n_panels=panels_for(M_REF),
        )
        _REFERENCE_OPERATORS[key] = _coupling_and_tip_operators(model, jnp.ones(1))
    cp, ops = _REFERENCE_OPERATORS[key]
    return eqx.tree_at(lambda c: c.lam, cp, cp.lam / tau), ops


def _setup(scene):
    name, tau, zeta, layout, inlet, T, nu, tol = scene
    model = ej.Model(
        tau=tau,
        zeta=zeta,
        layout=layout,
        n_modes=N_REF,
        n_pressure_modes=M_REF,
        n_panels=panels_for(M_REF),
    )
    cp, ops = _reference_operators(layout, tau)
    gain, z = model.gain, model.zeta
    if nu is not None:
        nu_j = jnp.asarray(nu)

        def run(N, M):
            nm = (jnp.arange(N_REF) < N).astype(float)
            mm = (jnp.arange(M_REF) < M).astype(float)
            return np.asarray(_frf_tip(cp, gain, z, ops, nm, mm, nu_j))

        u_max = 1.0
    else:
        T_j = jnp.asarray(T)
        grid = keep = None
        if inlet.exponential_terms() is None:
            step = float(inlet.width) / 64 if isinstance(inlet, ej.Bump) else None
            grid, keep = _hold_grid(inlet, T, step)
            grid, keep = jnp.asarray(grid), jnp.asarray(keep)

        def run(N, M):
            nm = (jnp.arange(N_REF) < N).astype(float)
            mm = (jnp.arange(M_REF) < M).astype(float)
            return np.asarray(_time_tip(cp, gain, z, ops, nm, mm, inlet, T_j, grid, keep))

        fine = np.linspace(0.0, float(T[-1]), 4001)
        u_max = max(np.max(np.abs(np.asarray(inlet(jnp.asarray(fine))))), abs(inlet.initial_level))
    static = float(np.max(np.abs(np.asarray(model.static_deflection(jnp.linspace(0, 1, 33))))))
    scale = static * float(u_max)
    ref = run(N_REF, M_REF)
    return run, ref, scale


def _brute_force(run, ref, scale, tol, n_eval):
    def err(N, M):
        return float(np.max(np.abs(run(N, M) - ref))) / scale

    # Branch and bound on the cost model, which grows with N and with M: at each N only the
    # M that could still undercut the best so far are searched, and once the smallest M at
    # an N cannot, no larger N can. The same optimum as the full sweep (ties keep the first,
    # as ``c < best`` always did), with fewer evaluations.
    best = (np.inf, None)
    for N in N_GRID:
        cheaper = [i for i, M in enumerate(M_GRID) if cost_model(N, M, n_eval, 1) < best[0]]
        if not cheaper:
            break
        top = cheaper[-1]
        if err(N, M_GRID[top]) > tol:
            continue
        lo, hi = -1, top  # M_GRID[hi] adequate
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if err(N, M_GRID[mid]) <= tol:
                hi = mid
            else:
                lo = mid
        c = cost_model(N, M_GRID[hi], n_eval, 1)
        if c < best[0]:
            best = (c, (N, M_GRID[hi]))
    return best, err


@pytest.fixture(scope="module")
def outcomes():
    results = []
    for scene in SCENES:
        name, tau, zeta, layout, inlet, T, nu, tol = scene
        run, ref, scale = _setup(scene)
        model = ej.Model(tau=tau, zeta=zeta, layout=layout)
        t0 = time.perf_counter()
        p = plan(model, inlet, T, nu, X=1.0, tolerance=tol)
        t_plan = time.perf_counter() - t0
        n_eval = len(nu) if nu is not None else len(T)
        (best_cost, best_cfg), err = _brute_force(run, ref, scale, tol, n_eval)
        N, M = min(p.n_modes, N_REF), min(p.n_pressure_modes, M_REF)
        actual = err(N, M)
        results.append((name, p, actual, best_cost, best_cfg, tol))
        RECORD.append(
            f"{name:18s} plan N={p.n_modes:3d} M={p.n_pressure_modes:5d} est={p.estimated_error:.1e}"
            f" err={actual:.1e} cost={p.cost:.3g} best={best_cfg} {best_cost:.3g}"
            f" ratio={p.cost / best_cost:.2f} plan {t_plan:.2f}s"
        )
    print("\n".join(RECORD))
    return results


def test_suite_spans_regimes_inlets_layouts():
    assert len(SCENES) >= 20
    taus = [s[1] for s in SCENES]
    assert min(taus) <= 1e-6 and max(taus) >= 1e4
    kinds = {type(s[4]).__name__ for s in SCENES if s[4] is not None}
    assert kinds >= {"Step", "SmoothedStep", "Sine", "Release", "Samples", "Bump"}
    layouts = {type(s[3]).__name__ for s in SCENES}
    assert layouts >= {"Uniform", "ModeIsolating", "Segments", "Chebyshev"}


@pytest.mark.slow
def test_plans_meet_target(outcomes):
    failed = [(n, p.n_modes, p.n_pressure_modes, a) for n, p, a, _, _, tol in outcomes if a > tol]
    assert not failed, failed


@pytest.mark.slow
def test_plans_cost_at_most_twice_brute_force(outcomes):
    ratios = {n: p.cost / best for n, p, _, best, _, _ in outcomes}
    bad = {n: r for n, r in ratios.items() if r > 2.0}
    assert not bad, bad


@pytest.mark.slow
def test_regimes_reported(outcomes):
    regimes = {n: p.regime for n, p, *_ in outcomes}
    assert regimes["inviscid-step"] == "inviscid" and regimes["frf-inviscid"] == "inviscid"
    assert regimes["extreme-step"] == "quasi-static"
    assert regimes["coupled-step"] == "coupled"


def test_overrides_and_apply():
    model = ej.Model(tau=1e-2, zeta=0.11)
    p = plan(model, ej.Step(1.0), T_SHORT, tolerance=1e-3, n_modes=7)
    assert p.n_modes == 7
    q = plan(model, ej.Samples(T_SHORT, np.ones_like(T_SHORT)), T_SHORT, method="lti")
    assert q.method == "lti"
    applied = p.apply(model)
    assert applied.n_modes == 7 and applied.n_pressure_modes == p.n_pressure_modes
    assert float(applied.tau) == 1e-2 and float(applied.zeta) == 0.11


def test_planner_binds_no_jax_primitive(monkeypatch):
    """The planner is numpy only: no JAX operation (eager or compiled) runs inside plan()."""
    import jax._src.core as jax_core

    models = [
        (ej.Model(tau=1e-2, zeta=0.11, layout=ej.Chebyshev([0.2, 1.0])), ej.SmoothedStep(1.0, 0.3)),
        (ej.Model(tau=1.0, zeta=0.05, layout=ej.ModeIsolating(2)), ej.Bump(1.0, 0.5)),
        (ej.Model(tau=1e-1, zeta=0.11, layout=ej.Segments([1.0, -0.5])), SAMPLES),
    ]

    def forbidden(self, *args, **kwargs):
        raise AssertionError(f"plan() ran the JAX primitive {self.name}")

    monkeypatch.setattr(jax_core.Primitive, "bind", forbidden)
    for model, inlet in models:
        plan(model, inlet, T_SHORT, X=[0.5, 1.0], tolerance=1e-3)
        plan(model, nu=NU, X=1.0, tolerance=1e-3)


@pytest.mark.parametrize(
    "layout, length_ratio",
    [
        (ej.Uniform(1.3), 0.4),
        (ej.Chebyshev([0.2, 1.0, -0.3]), 0.0),  # changes sign: |Φ| has a kink
        (ej.Segments([1.0, -0.5, 2.0], [0.0, 0.3, 0.55, 1.0]), 0.1),
        (ej.ModeIsolating(3), 0.0),
        (ej.Sampled([0.0, 0.4, 1.0], [1.0, 0.2, 0.8]), 0.0),
    ],
)
@pytest.mark.slow
def test_numpy_modal_data_matches_model(layout, length_ratio):
    """The planner's numpy layout integrals equal the Model's JAX quadrature (a second rule)."""
    from efn_jax._analysis._modal_data import modal_data as _modal_data

    N, M = 6, 24
    model = ej.Model(
        tau=1.0, zeta=0.1, layout=layout, length_ratio=length_ratio, n_modes=N, n_pressure_modes=M
    )
    X = np.array([0.3, 0.55, 1.0])
    data = _modal_data(layout, length_ratio, X)
    cp, (psi, i2phi, d, _) = _coupling_and_tip_operators(model, jnp.asarray(X))
    scale = float(np.max(np.abs(np.asarray(cp.j))))
    # Both are 12-node Gauss rules converged to ~1e-13; 1e-10 leaves room for the different
    # panel splits (the planner also cuts at the output points).
    np.testing.assert_allclose(data.j[:N, :M], np.asarray(cp.j), rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(data.omega[:N], np.asarray(cp.omega), rtol=1e-14)
    np.testing.assert_allclose(data.psi[:, :N], np.asarray(psi), rtol=0, atol=1e-12)
    np.testing.assert_allclose(data.d[:, :M], np.asarray(d), rtol=0, atol=1e-10)
    static = np.asarray(model.static_deflection(jnp.linspace(0.0, 1.0, 401)))
    # maxima over ~270 sub-panel edges and over 401 points: an interior extremum is missed by
    # O(h²) relative, h ≤ 1/270
    assert data.i2_max == pytest.approx(np.max(np.abs(static)), rel=1e-4)


@pytest.mark.parametrize(
    "inlet", [ej.Step(0.7), ej.SmoothedStep(1.0, 0.4), ej.Sine(1.0, 3.0, 0.5), ej.Release(1.0)]
)
@pytest.mark.slow
def test_closed_drive_matches_first_order_hold(inlet):
    """The closed-form modal drive equals exact propagation of the inlet sampled finely.

    Reference: ``_propagate`` integrates ``z' = −r z + P_in'`` exactly for the piecewise-linear
    interpolant of P_in on a grid of step 1e-3, whose error is O(Δ²·max|P_in''|) ~ 1e-5 here.
    """
    from efn_jax._analysis._drives import closed_drive as _closed_drive
    from efn_jax._analysis._drives import exponential_terms as _exponential_terms
    from efn_jax._analysis._drives import inlet_pieces as _inlet_pieces
    from efn_jax._analysis._drives import propagate as _propagate

    T = np.linspace(0.0, 4.0, 21)
    grid = np.union1d(np.linspace(0.0, 4.0, 4001), T)
    terms = _exponential_terms(inlet)
    u, jumps = _inlet_pieces(inlet, terms, grid)
    rates = np.array([0.3, 5.0, 400.0, 0.11 - 4.7j, 0.11 + 22.0j])
    closed = _closed_drive(rates, terms, jumps[0.0], T)
    held = _propagate(rates, grid, u, jumps, T)
    np.testing.assert_allclose(closed, held, rtol=0, atol=2e-5)
    assert np.all(closed[0] == 0)  # T = 0 is the rest state


@pytest.mark.slow
def test_estimate_of_given_counts_bounds_the_error():
    """For a fixed (N, M) the a-priori estimate is an upper estimate of the true error that is
    not vacuous: reference N = 30, M = 256 (converged to ≪ 1e-5 of S₀ for this scene)."""
    T = np.linspace(0.0, 20.0, 41)
    model = ej.Model(tau=1e-2, zeta=0.11)
    inlet = ej.Step(1.0)
    p = plan(model, inlet, T, tolerance=1e-3, n_modes=4, n_pressure_modes=3)
    assert (p.n_modes, p.n_pressure_modes) == (4, 3)
    small = ej.response(p.apply(model), inlet, T).tip
    ref = ej.response(model.with_truncation(30, 256), inlet, T).tip
    actual = float(np.max(np.abs(np.asarray(small) - np.asarray(ref)))) / p.scale
    assert actual <= p.estimated_error <= 30 * actual
    assert p.estimated_error == pytest.approx(p.beam_tail + p.pressure_tail, rel=1e-12)


# -- beam theory (issue 13): Euler–Bernoulli or Timoshenko from the scene ------------------------
TABLE_I = ej.Actuator.gamus2018()
# h/L = 0.0025 (Table I: 0.06): r², s² are 576× smaller
SLENDER = ej.Actuator.gamus2018(h=0.0005, h_f=0.0001)
T_STEP = np.linspace(0.0, 20.0, 201)  # a 20-beam-time step, the planner's default scene


def _water(actuator):
    return ej.Model.from_actuator(actuator, "water", tau_source="paper")


def test_beam_choice_slender_is_euler_bernoulli():
    p = plan(_water(SLENDER), ej.Step(1.0), T_STEP, tolerance=1e-3, **SLENDER.beam_parameters())
    assert isinstance(p.beam, ej.EulerBernoulli)
    assert isinstance(p.apply(_water(SLENDER)).beam, ej.EulerBernoulli)
    assert 0 < p.beam_error < 1e-3 and "≤ target" in p.beam_reason


def test_beam_choice_table_i_step_is_timoshenko_and_estimate_is_the_documented_one():
    from efn_jax._analysis._validity import beam_theory_error_estimate

    groups = TABLE_I.beam_parameters()
    model = _water(TABLE_I)
    p = plan(model, ej.Step(1.0), T_STEP, tolerance=1e-3, **groups)
    assert isinstance(p.beam, ej.Timoshenko) and p.beam_error > 1e-3
    thick = p.apply(model)
    assert isinstance(thick.beam, ej.Timoshenko)
    assert (thick.rotary_inertia, thick.shear_flexibility) == pytest.approx(
        (groups["rotary_inertia"], groups["shear_flexibility"]), rel=1e-12
    )
    est = p.beam_estimate
    ref = beam_theory_error_estimate(
        model.with_truncation(p.n_modes, 1), 20.0, nu_max=est["nu_max"], **groups
    )
    # the same formula; the planner's layout integrals are a second quadrature (~1e-13)
    assert p.beam_error == pytest.approx(ref["estimate"], rel=1e-9)
    assert est["highest_mode"] == ref["highest_mode"] == 2
    # a Timoshenko model of the scene gives its own r², s² to "auto"
    assert isinstance(plan(thick, ej.Step(1.0), T_STEP, tolerance=1e-3).beam, ej.Timoshenko)


def test_beam_choice_forced_and_refused():
    groups = TABLE_I.beam_parameters()
    model = _water(TABLE_I)
    p = plan(model, ej.Step(1.0), T_STEP, tolerance=1e-3, beam="euler-bernoulli", **groups)
    assert isinstance(p.beam, ej.EulerBernoulli)
    assert p.beam_error > 1e-3 and "forced" in p.beam_reason
    q = plan(_water(SLENDER), ej.Step(1.0), T_STEP, beam="timoshenko", **SLENDER.beam_parameters())
    assert isinstance(q.beam, ej.Timoshenko)
    assert isinstance(q.apply(_water(SLENDER)).beam, ej.Timoshenko)
    # a Timoshenko model forced back to Euler–Bernoulli
    back = p.apply(ej.Model.from_actuator(TABLE_I, "water", beam="timoshenko"))
    assert isinstance(back.beam, ej.EulerBernoulli) and back.rotary_inertia == 0.0
    # without r², s² there is nothing to estimate: auto keeps Euler–Bernoulli
    plain = plan(ej.Model(tau=1e-2, zeta=0.11), ej.Step(1.0), T_STEP)
    assert isinstance(plain.beam, ej.EulerBernoulli) and plain.beam_error is None
    with pytest.raises(ValueError, match="rotary_inertia r² and shear_flexibility"):
        plan(ej.Model(tau=1e-2, zeta=0.11), ej.Step(1.0), T_STEP, beam="timoshenko")
    with pytest.raises(ValueError, match="did you mean 'timoshenko'"):
        plan(model, ej.Step(1.0), T_STEP, beam="timoshenk", **groups)
    with pytest.raises(ValueError, match="shear_flexibility must be finite and in"):
        plan(model, ej.Step(1.0), T_STEP, rotary_inertia=1e-4, shear_flexibility=2.0)


def test_beam_choice_binds_no_jax_primitive(monkeypatch):
    import jax._src.core as jax_core

    model, groups, step = _water(TABLE_I), TABLE_I.beam_parameters(), ej.Step(1.0)

    def forbidden(self, *args, **kwargs):
        raise AssertionError(f"plan() ran the JAX primitive {self.name}")

    monkeypatch.setattr(jax_core.Primitive, "bind", forbidden)
    # r², s² not seen before: the Timoshenko spectrum is computed here, in numpy
    plan(model, step, T_SHORT, rotary_inertia=2.5e-4, shear_flexibility=9e-4)
    p = plan(model, nu=NU, tolerance=1e-3, **groups)
    assert isinstance(p.beam, ej.Timoshenko) and p.beam_estimate["horizon"] is None


@pytest.mark.slow
def test_beam_choice_in_scene_info_and_forcing():
    """``efn-jax info`` reports the beam, the estimate and the reason; [solver] beam forces."""
    import contextlib
    import io
    import json

    from efn_jax import cli

    def info(*sets):
        out, err = io.StringIO(), io.StringIO()
        args = ["info", "--json", "--set", "output.frf=false", "--set", "output.n_times=201"]
        for s in sets:
            args += ["--set", s]
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli.main(args)
        return code, out.getvalue(), err.getvalue()

    code, out, _ = info()
    model = json.loads(out)["model"]
    assert code == 0 and model["beam"] == "timoshenko"
    choice = model["beam_choice"]
    assert choice["estimate"] > 1e-3 and choice["request"] == "auto"
    assert choice["per_output"]["time_response"]["detail"]["highest_mode"] >= 2
    code, out, _ = info("solver.beam=euler-bernoulli")
    model = json.loads(out)["model"]
    assert model["beam"] == "euler-bernoulli" and model["beam_choice"]["estimate"] > 1e-3
    code, _, err = info("solver.beam=timoshenk")
    assert code == 2 and "did you mean 'timoshenko'" in err
    code, _, err = info("solver.method=fd", "solver.beam=timoshenko")
    assert code == 2 and "[solver] beam" in err
