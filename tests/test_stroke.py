"""Stroke-aware isolation (efn_jax._design._stroke).

References: the static tip of ``Φ ≡ c`` is ``−K c/2`` (stroke fraction ``c/Φ_ref``); the
tanh bound; ``I₂[Ψ_k''](1) = Ψ_k(1) = ±2`` (integrate ``∫(1 − ξ)Ψ_k''`` by parts with the
clamped-free conditions), so ``Ψ_k''`` at the density bound has stroke
``2Φ_max/(max|Ψ_k''| Φ_ref/2)``; central differences of the augmented objective; and, for
the traced front, an lti time-domain re-evaluation of the final design's leakage and stroke.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej

BASE = ej.Model(tau=0.1, zeta=0.11, n_modes=4, n_pressure_modes=8)


@pytest.mark.slow
def test_bounded_parametrisation_and_uniform_stroke():
    param = ej.BoundedChebyshev(5, phi_max=1.5, level=0.75)
    layout = param.constrain(param.init("uniform"))
    X = jnp.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(layout(X), 0.75, rtol=1e-14)
    model = eqx.tree_at(lambda m: m.layout, BASE, layout)
    # Φ ≡ 0.75 against the reference Φ ≡ 0.5: 1.5 times the stroke.
    assert float(ej.stroke_fraction(model, reference=0.5)) == pytest.approx(1.5, rel=1e-13)
    wild = param.constrain(jnp.asarray([30.0, -50.0, 80.0, 10.0, -60.0, 40.0]))
    assert float(jnp.max(jnp.abs(wild(jnp.linspace(0, 1, 1001))))) <= 1.5
    start = param.constrain(param.init("mode:2"))
    psi2 = ej.ModeIsolating(2)(X)
    corr = np.corrcoef(np.asarray(start(X)), np.asarray(psi2))[0, 1]
    assert corr > 0.99


@pytest.mark.slow
def test_mode_isolating_reference_stroke_is_analytic():
    iso = ej.Isolate(2, band=(0.0, 40.0), inviscid=True)
    ref = ej.mode_isolating_reference(iso, BASE, 2, phi_max=2.0, reference=1.0)
    x = np.linspace(0.0, 1.0, 200001)
    peak = np.max(np.abs(np.asarray(ej.mode_shape(jnp.asarray(x), 2, derivative=2))[:, -1]))
    assert ref["max_stroke"] == pytest.approx(2.0 * 2.0 / (peak * 0.5), rel=1e-8)
    assert ref["leakage"] < 1e-20  # inviscid Ψ_2'' is exact


@pytest.mark.slow
def test_stroke_floor_gradient_and_inactive_term():
    iso = ej.Isolate(2, band=(0.0, 40.0))
    param = ej.BoundedChebyshev(4, phi_max=2.0)
    floor = ej.StrokeFloor(iso, floor=0.6, rho=50.0, multiplier=0.3).check(BASE)

    def f(theta, objective=floor):
        return objective(eqx.tree_at(lambda m: m.layout, BASE, param.constrain(theta)))

    theta = param.init("mode:2") + 0.05
    grad = jax.jit(jax.grad(f))(theta)  # one compile instead of op-by-op dispatch
    direction = jnp.asarray(np.random.default_rng(2).standard_normal(theta.shape))
    h = 1e-5
    fj = jax.jit(f)
    fd = (fj(theta + h * direction) - fj(theta - h * direction)) / (2 * h)
    exact = float(jnp.dot(grad, direction))
    assert abs(exact - float(fd)) <= 1e-6 * abs(exact)
    # Feasible with λ = 0: the augmented term vanishes and the objective is the leakage's.
    loose = ej.StrokeFloor(iso, floor=1e-3)
    uniform = param.init("uniform")
    assert float(f(uniform, loose)) == pytest.approx(float(f(uniform, iso)), rel=1e-14)
    with pytest.raises(ValueError, match="floor must be a stroke fraction > 0"):
        ej.StrokeFloor(iso, floor=0.0)


@pytest.mark.slow
def test_front_by_continuation_is_checked_in_time():
    # A floor is a lower bound and, at fixed τ, the leakage does not depend on the scale of Φ
    # while the stroke is linear in it: the design traced at a higher floor (or it rescaled)
    # is feasible at a lower one, so a continued front cannot get worse going down (below its
    # knee the equality-held continuation used to: 9.05e-3 at 10 % vs 8.33e-4 at 30 %, study 5).
    iso = ej.Isolate(2)  # bump-weighted, viscous τ = 0.1
    param = ej.BoundedChebyshev(6, phi_max=2.0)
    points = ej.trace_front(iso, BASE, param, [1.0, 0.4, 0.2, 0.1], rounds=2, steps=25)
    L = [p.leakage for p in points]
    assert all(b <= a for a, b in zip(L, L[1:])), L  # less stroke asked, never more leakage
    assert L[1] < L[0], L
    uniform = eqx.tree_at(lambda m: m.layout, BASE, ej.Uniform(1.0))
    assert L[0] < iso.leakage(uniform)
    for p in points:
        # Each point on a fresh model from its own θ: the stated leakage to 1e-12; feasible at
        # its floor within trace_front's tolerance (1 %); the stroke again from the settled
        # tip of an lti step response (ζT = 0.11·300 = 33).
        fresh = ej.Model(tau=0.1, zeta=0.11, n_modes=4, n_pressure_modes=8)
        model = eqx.tree_at(lambda m: m.layout, fresh, param.constrain(jnp.asarray(p.params)))
        leak = float(ej.Isolate(2).check(model).leakage(model))
        assert abs(leak - p.leakage) <= 1e-12 * leak
        assert p.stroke >= p.floor * (1 - 1e-2), (p.floor, p.stroke)
        r = ej.response(model, ej.Step(1.0), jnp.asarray([0.0, 150.0, 300.0]), method="lti")
        assert float(r.tip[-1]) / -0.5 == pytest.approx(p.stroke, rel=1e-9)
    # Independent evaluation of the last design's leakage: an lti bump response projected on
    # the modes (1 %: the bump check's quadrature and horizon).
    model = eqx.tree_at(lambda m: m.layout, BASE, points[-1].layout)
    check = ej.verify_leakage(model, 2, horizon=30.0)
    assert check["time"] == pytest.approx(L[-1], rel=1e-2), check


def test_front_rejects_bad_floors():
    with pytest.raises(ValueError, match="floors must be stroke fractions > 0"):
        ej.trace_front(ej.Isolate(2), BASE, ej.BoundedChebyshev(3), [0.5, -1.0])


def test_front_envelope_is_the_least_leakage_with_enough_stroke():
    # Hand-made points: the 0.1 point is worse than the 0.3 one, which has more stroke.
    from efn_jax._design._stroke import FrontPoint, front_envelope, front_table

    layout = ej.Uniform(1.0)

    def point(floor, stroke, leakage):
        return FrontPoint(floor, stroke, leakage, jnp.zeros(1), layout, 1, 0.0)

    points = [point(1.0, 0.999, 0.2), point(0.3, 0.2995, 8e-4), point(0.1, 0.1, 9e-3)]
    # 0.999 ≥ 1.0·(1 − 1e-2): the first point counts at its own floor (the tolerance)
    assert front_envelope(points) == [(0.2, 0), (8e-4, 1), (8e-4, 1)]
    # with no tolerance the first point (stroke 0.999 < 1) is infeasible at floor 1
    L0, j0 = front_envelope(points, feasibility=0.0)[0]
    assert np.isnan(L0) and j0 == -1
    rows = front_table({"a": points}).splitlines()
    assert rows[0].endswith("dominated,envelope_leakage,envelope_floor")
    assert rows[3].split(",")[-2:] == ["0.0008", "0.3"]
