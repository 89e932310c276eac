"""FRF shaping objectives (efn_jax._design._shaping).

References: central differences of the objectives in the layout parameters (the gradient goes
through :func:`efn_jax.frf`); a target curve generated from a known layout (the objective is
zero there); and for the designed peak, the steady-state amplitude of an lti time response to
a sine at ν* (ζ = 0.3: transients fall by e^{−ζT} ≈ 1e-8 by T = 60, so the last periods are the
steady state to ~1e-6; the first-order hold costs ~1e-4; the amplitude is a least-squares fit of cos/sin over two periods).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej

BASE = ej.Model(tau=1e-2, zeta=0.3, n_modes=4, n_pressure_modes=8)
OMEGA = np.asarray(ej.cantilever_eigenvalues(4)) ** 2
PARAM = ej.SmoothChebyshev(4)


def _objective_of_theta(objective):
    objective.check(BASE)

    def f(theta):
        from equinox import tree_at

        return objective(tree_at(lambda m: m.layout, BASE, PARAM.constrain(theta)))

    return f


@pytest.mark.parametrize(
    "make",
    [
        lambda: ej.PeakAt(OMEGA[1], bound=0.05),
        lambda: ej.MatchMagnitude(np.linspace(1.0, 60.0, 9), lambda nu: -10.0 + 0 * nu),
    ],
    ids=["peak", "match"],
)
@pytest.mark.slow
def test_gradients_match_central_differences(make):
    # Tolerance 1e-6 relative: h = 1e-5 gives an O(h²) ≈ 1e-10 truncation and ~1e-11/h
    # rounding on objectives of order 1–100.
    f = _objective_of_theta(make())
    theta = jnp.asarray([0.3, 1.0, -0.4, 0.2, 0.1])
    grad = jax.grad(f)(theta)
    direction = jnp.asarray(np.random.default_rng(1).standard_normal(5))
    h = 1e-5
    fd = (f(theta + h * direction) - f(theta - h * direction)) / (2 * h)
    exact = float(jnp.dot(grad, direction))
    assert abs(exact - float(fd)) <= 1e-6 * abs(exact), (exact, float(fd))


@pytest.mark.slow
def test_match_magnitude_is_zero_on_its_own_target():
    nu = np.linspace(1.0, 60.0, 9)
    theta = jnp.asarray([0.3, 1.0, -0.4, 0.2, 0.1])
    model = ej.Model(
        tau=1e-2, zeta=0.3, layout=PARAM.constrain(theta), n_modes=4, n_pressure_modes=8
    )
    H = np.asarray(ej.frf(model, nu).tip)
    match = ej.MatchMagnitude(nu, 20 * np.log10(np.abs(H))).check(model)
    assert float(match(model)) < 1e-24
    report = match.report(BASE)
    assert report["rms_error_db"] > 0.1


@pytest.mark.slow
def test_designed_peak_checked_in_time():
    peak = ej.PeakAt(OMEGA[1], bound=0.2)
    result = ej.optimise(peak, BASE, PARAM, steps=25, progress=False)
    report = peak.report(result.model)
    start = peak.report(BASE.__class__(tau=1e-2, zeta=0.3, n_modes=4, n_pressure_modes=8))
    assert report["amplitude_at_target"] > start["amplitude_at_target"]
    assert report["worst_ratio"] < 0.2 * 1.02, report
    # Independent: steady sine response at ν* from an lti simulation.
    nu = float(OMEGA[1])
    period = 2 * np.pi / nu
    T = np.linspace(0.0, 60.0 + 2 * period, 6001)
    # The first-order hold of a sine keeps its fundamental to sinc²(νΔ/2) ≈ 1 − (νΔ)²/12:
    # 8e-5 for Δ = period/200, hence the 5e-4 tolerance.
    r = ej.response(
        result.model, ej.Sine(1.0, nu), jnp.asarray(T), method="lti", max_step=period / 200
    )
    keep = T >= 60.0
    basis = np.stack([np.cos(nu * T[keep]), np.sin(nu * T[keep])], axis=1)
    coef, *_ = np.linalg.lstsq(basis, np.asarray(r.tip)[keep], rcond=None)
    assert np.hypot(*coef) == pytest.approx(report["amplitude_at_target"], rel=5e-4)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="nu_star = 200 is not below"):
        ej.PeakAt(200.0).check(BASE)
    with pytest.raises(ValueError, match="bound must be a finite number > 0"):
        ej.PeakAt(20.0, bound=0.0)
    with pytest.raises(ValueError, match=r"others must be mode numbers in \[1, 4\]"):
        ej.PeakAt(20.0, others=[7]).check(BASE)
    with pytest.raises(ValueError, match="target_db must give a finite value per frequency"):
        ej.MatchMagnitude([1.0, 2.0], [0.0])
    with pytest.raises(ValueError, match="not below the model's highest resonance"):
        ej.MatchMagnitude([1.0, 500.0], [0.0, 0.0]).check(BASE)
