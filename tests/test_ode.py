"""Tests of the diffrax solvers: ``method="ode"`` (modal ODEs) and ``method="pde"`` (MOL).

References are independent of the code under test: ``closed`` (exact modal superposition) and
``lti`` (exact first-order hold; exact for piecewise-linear ``Samples``). Errors are measured
relative to the steady tip deflection ``|K|/2`` of the uniform layout (``SCALE``).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej

SCALE = 0.5  # |steady tip| for K = 1, uniform layout
X3 = jnp.array([0.0, 0.5, 1.0])


def model(tau, zeta=0.11, gain=1.0, n_modes=5, n_pressure_modes=200, **kw):
    return ej.Model(
        tau=tau, zeta=zeta, gain=gain, n_modes=n_modes, n_pressure_modes=n_pressure_modes, **kw
    )


def max_error(a, b):
    return float(jnp.max(jnp.abs(a.deflection - b.deflection))) / SCALE


# -- ode vs closed ------------------------------------------------------------------------------


SLOW = pytest.mark.slow


@pytest.mark.parametrize(
    "tau",
    [
        pytest.param(1e-4, marks=SLOW),
        1e-2,
        pytest.param(1.0, marks=SLOW),
        pytest.param(100.0, marks=SLOW),
    ],
)
@pytest.mark.slow
def test_ode_matches_closed_step(tau):
    # Same truncation (N = 5, M = 200) on both sides, so the only difference is the time
    # integration: the target is 1e-6 of the steady tip; measured (N = 10) 3e-9 (τ ≤ 1e-2) to
    # 2.7e-7 (τ = 1, where the slow pressure modes dominate the Kvaerno5 error at rtol 1e-8).
    # N = 5 keeps the explicit beam solve at ~6k steps (its cost grows like ω_N = α_N²).
    T = jnp.linspace(0.0, 20.0, 201)
    m = model(tau)
    ref = ej.response(m, ej.Step(1.0), T, X3, method="closed")
    r = ej.response(m, ej.Step(1.0), T, X3, method="ode")
    err = max_error(r, ref)
    print(f"ode vs closed, step, tau={tau:g}: max |ΔD|/0.5 = {err:.2e}")
    assert err < 1e-6
    assert r.method == "ode"
    np.testing.assert_allclose(r.deflection[0], 0.0, atol=1e-14)  # rest at T = 0
    np.testing.assert_allclose(r.pressure, ref.pressure, atol=1e-6)


@pytest.mark.parametrize(
    "inlet", [ej.SmoothedStep(1.0, 0.3), ej.Sine(1.0, 3.0, 0.4)], ids=["smoothed", "sine"]
)
@pytest.mark.slow
def test_ode_matches_closed_other_inlets(inlet):
    # Sine with phase 0.4 also jumps at T = 0 (to sin 0.4). Tolerance as above.
    T = jnp.linspace(0.0, 5.0, 51)
    m = model(1e-2)
    err = max_error(
        ej.response(m, inlet, T, X3, method="ode"), ej.response(m, inlet, T, X3, method="closed")
    )
    print(f"ode vs closed, {type(inlet).__name__}: {err:.2e}")
    assert err < 1e-6


@pytest.mark.slow
def test_ode_steady_state():
    # Heavily damped (ζ = 0.9: transient ~ e^{-0.9·30} ≈ 2e-12) so that T = 30 is steady:
    # D → −K X²/2 (the analytic steady state, independent of any modal truncation).
    X = jnp.array([0.25, 0.5, 1.0])
    r = ej.response(
        model(1e-2, zeta=0.9, gain=2.0), ej.Step(1.0), jnp.array([0.0, 30.0]), X, method="ode"
    )
    np.testing.assert_allclose(r.deflection[0], 0.0, atol=1e-14)
    np.testing.assert_allclose(r.deflection[-1], -2.0 * X**2 / 2, rtol=1e-7, atol=1e-9)


# -- ode vs lti (inlets without a closed form) --------------------------------------------------


@pytest.mark.slow
def test_ode_matches_lti_samples():
    # lti is exact for piecewise-linear samples; the late first sample (T = 0.5) is a jump
    # from 0, the interior samples are kinks (both passed to jump_ts).
    inlet = ej.Samples(jnp.array([0.5, 1.0, 2.0, 3.0, 4.0]), jnp.array([1.0, 0.4, 0.8, -0.2, 0.3]))
    T = jnp.linspace(0.0, 6.0, 61)
    m = model(1e-2)
    err = max_error(
        ej.response(m, inlet, T, X3, method="ode"), ej.response(m, inlet, T, X3, method="lti")
    )
    print(f"ode vs lti, Samples: {err:.2e}")
    assert err < 1e-6


@pytest.mark.slow
@SLOW
def test_ode_matches_lti_bump():
    # lti holds the inlet linearly between grid points: its error is O(Δ²) — with
    # max_step = 2e-4 and width 0.5 it is ~1e-8 (checked by halving Δ), well inside 1e-6.
    inlet = ej.Bump(1.0, 0.5)
    T = jnp.linspace(0.0, 3.0, 31)
    m = model(1e-2)
    ref = ej.response(m, inlet, T, X3, method="lti", max_step=2e-4)
    err = max_error(ej.response(m, inlet, T, X3, method="ode"), ref)
    print(f"ode vs lti, Bump: {err:.2e}")
    assert err < 1e-6


# -- extremes -----------------------------------------------------------------------------------


@pytest.mark.slow
@SLOW
@pytest.mark.parametrize("tau, zeta", [(1e-8, 0.11), (1e6, 0.11), (1e-2, 0.0)])
def test_ode_extremes(tau, zeta):
    # τ = 1e-8: λ_m = β_m²/τ from 2.5e8 to λ_M ≈ 3.8e11; the modes above 1e8·ω_N ≈ 2.0e10
    # are slaved to the inlet and the rest (m ≤ 4, the same set at any M ≥ 5) go through the
    # L-stable pressure solve; τ = 1e6: the channel barely fills (D ≈ 0 but the comparison is
    # absolute); ζ = 0: undamped ringing. M = 20 rather than 200: the stiffness that is tested
    # does not depend on M, while the implicit solve's dense Newton matrix (M × M) made the
    # τ = 1e-8 case take six minutes (26 s now); M = 200 is covered by the tests above.
    T = jnp.linspace(0.0, 5.0, 51)
    m = model(tau, zeta=zeta, n_pressure_modes=20)
    r = ej.response(m, ej.Step(1.0), T, X3, method="ode")
    assert bool(jnp.all(jnp.isfinite(r.deflection)))
    err = max_error(r, ej.response(m, ej.Step(1.0), T, X3, method="closed"))
    print(f"ode extremes tau={tau:g} zeta={zeta:g}: {err:.2e}")
    assert err < 1e-6


@SLOW
def test_ode_release():
    # Starts at rest in the pressurised steady state (initial_level = P̄).
    T = jnp.linspace(0.0, 3.0, 31)
    m = model(1e-2)
    inlet = ej.Release(1.0)
    r = ej.response(m, inlet, T, X3, method="ode")
    np.testing.assert_allclose(r.deflection[0], -(X3**2) / 2, atol=1e-12)
    assert max_error(r, ej.response(m, inlet, T, X3, method="closed")) < 1e-6


@pytest.mark.slow
def test_ode_max_steps_errors():
    m = model(1e-2)
    # Up-front estimate (T·ω_N/3 ≈ 3e6 steps for T = 1e4).
    with pytest.raises(ValueError, match="max_steps"):
        ej.response(m, ej.Step(1.0), jnp.array([0.0, 1e4]), method="ode")
    # Estimate passes (T·ω_5/3 ≈ 330) but the solve needs ~1500 steps: diffrax's limit →
    # ValueError.
    with pytest.raises(ValueError, match="max_steps=500"):
        ej.response(m, ej.Step(1.0), jnp.array([0.0, 5.0]), method="ode", max_steps=500)
    with pytest.raises(ValueError, match="solver"):
        ej.response(m, ej.Step(1.0), jnp.array([0.0, 1.0]), method="ode", solver="euler")


# -- jit ----------------------------------------------------------------------------------------

_TRACES = []


class _CountingStep(ej.Inlet):
    """A step whose evaluation records a Python side effect: it runs only while tracing.

    It subclasses the abstract ``Inlet`` (``Step`` is final) and delegates to ``Step``.
    """

    amplitude: jax.Array = eqx.field(converter=jnp.asarray)

    def __call__(self, T):
        _TRACES.append(1)
        return ej.Step(self.amplitude)(T)


@pytest.mark.slow
def test_ode_no_recompilation():
    T = jnp.linspace(0.0, 1.0, 11)
    ej.response(model(1e-2, n_modes=3), _CountingStep(1.0), T, method="ode")
    first = len(_TRACES)
    assert first > 0
    r = ej.response(
        model(0.5, zeta=0.2, gain=1.5, n_modes=3), _CountingStep(0.7), T + 0.5, method="ode"
    )
    assert len(_TRACES) == first  # new values, same shapes: no retrace
    assert bool(jnp.all(jnp.isfinite(r.deflection)))


# -- gradients ----------------------------------------------------------------------------------


@pytest.mark.slow
@SLOW
def test_ode_gradients_vs_finite_differences():
    # d(tip at T = 0.5, 1, 2)/d(τ, ζ, K, Chebyshev coefficients) by reverse mode through
    # diffeqsolve, against central differences of the exact closed response (smooth in the
    # parameters; FD of an adaptive solve would be polluted by step-selection jitter).
    # Step h = 1e-5 relative: FD truncation ~h² ≈ 1e-10, rounding ~1e-16/h ≈ 1e-11.
    # The ode solve at rtol 1e-11 is accurate to ~1e-10, so 1e-6 relative is a safe bound.
    T = jnp.array([0.0, 0.5, 1.0, 2.0])

    def build(p):
        return ej.Model(
            tau=p[0],
            zeta=p[1],
            gain=p[2],
            layout=ej.Chebyshev(p[3:]),
            n_modes=4,
            n_pressure_modes=60,
        )

    def tip(p, method, **options):
        return jnp.sum(
            jnp.array([1.0, 1.0, -0.5, 2.0])
            * ej.response(build(p), ej.Step(1.0), T, method=method, **options).tip
        )

    p0 = jnp.array([0.3, 0.11, 1.2, 1.0, 0.2])
    grad = jax.grad(tip)(p0, "ode", solver="dopri8", rtol=1e-11, atol=1e-13)
    fd = []
    for k in range(p0.shape[0]):
        h = 1e-5 * max(abs(float(p0[k])), 1.0)
        e = jnp.zeros_like(p0).at[k].set(h)
        fd.append((tip(p0 + e, "closed") - tip(p0 - e, "closed")) / (2 * h))
    fd = jnp.array(fd)
    rel = float(jnp.max(jnp.abs(grad - fd)) / jnp.max(jnp.abs(fd)))
    print(f"ode gradient vs central FD: grad={np.asarray(grad)}, rel err={rel:.2e}")
    assert bool(jnp.all(jnp.isfinite(grad)))
    assert rel < 1e-6


# -- float32 ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_ode_float32(float32):
    T = jnp.linspace(0.0, 2.0, 21)
    m = model(1e-2, n_modes=4, n_pressure_modes=100)
    # Tolerances a float32 state can meet (ε₃₂ ≈ 1.2e-7): tighter ones stall the step control.
    r = ej.response(m, ej.Step(1.0), T, X3, method="ode", rtol=1e-4, atol=1e-6)
    assert r.deflection.dtype == jnp.float32
    assert bool(jnp.all(jnp.isfinite(r.deflection)))
    ref = ej.response(m, ej.Step(1.0), T, X3, method="closed")
    # float32 closed form as the comparison (same dtype); rtol 1e-4 → ~1e-3 of the tip.
    assert max_error(r, ref) < 1e-3


# -- pde ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("tau", "grids", "finest_tol"),
    [
        # the default run checks the order on the two coarser grids; the slow runs the full
        # refinement and the bound on the finest grid
        (1e-2, (20, 40), np.inf),
        pytest.param(1e-2, (20, 40, 80), 1e-4, marks=SLOW),
        pytest.param(1.0, (20, 40, 80), 1e-4, marks=SLOW),
    ],
)
@pytest.mark.slow
def test_pde_converges_to_closed(tau, grids, finest_tol):
    # Reference: closed with M = 2000 pressure modes (its own truncation error ≪ the pde's);
    # same beam truncation N = 4 on both sides. Second-order FD + linear interpolation:
    # observed order ≈ 2 expected; the finest grid must reach 1e-4 of the steady tip.
    T = jnp.linspace(0.0, 4.0, 41)
    ref = ej.response(
        model(tau, n_modes=4, n_pressure_modes=2000), ej.Step(1.0), T, X3, method="closed"
    )
    m = model(tau, n_modes=4)
    errors = []
    for n in grids:
        errors.append(max_error(ej.response(m, ej.Step(1.0), T, X3, method="pde", n_grid=n), ref))
    orders = [np.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]
    print(f"pde vs closed(M=2000), tau={tau:g}: errors {errors}, observed orders {orders}")
    assert errors[-1] < finest_tol
    assert all(o > 1.7 for o in orders)
